#!/usr/bin/env python
"""Train a PPO or SAC policy on LadleCrane-v0 with Stable-Baselines3.

    python train.py --algo ppo                       # the shipped recipe (agents/hyperparams/ppo.yml)
    python train.py --algo ppo --timesteps 200000 --n-envs 8 --seed 1 -p learning_rate=1e-4
    python train.py --algo ppo --env-kwargs swing_weight=300 terminate_on_delivery=false
    python train.py --resume runs/ppo_20250101-120000          # continue from its last checkpoint
    python train.py --export runs/ppo_20250101-120000 --export-name ppo   # -> agents/policies/ppo.*

Hyperparameters come from ``agents/hyperparams/<algo>.yml`` (or ``--hyperparams FILE``), a file in
rl-zoo3's format keyed by env id (``default`` as fallback), so ``python -m rl_zoo3.train --algo ppo --env
LadleCrane-v0 --gym-packages crane_env --conf-file agents/hyperparams/ppo.yml`` trains the same recipe.
Keys beside the algorithm's constructor arguments, as in rl-zoo3: ``n_timesteps``, ``n_envs``, ``policy``,
``normalize`` (true/false or a dict / ``"dict(...)"`` string of VecNormalize arguments), ``env_kwargs``,
``env_wrapper`` (a class path, or a one-key dict {path: kwargs}, or a list of these), ``policy_kwargs`` (a dict
or a ``"dict(...)"`` string, with ``nn`` = torch.nn), schedules ``"lin_<value>"``.

Each run writes ``runs/<algo>_<timestamp>/`` (or ``--run-dir``):

    command.txt            the exact command line(s) (one per invocation, resumes appended)
    config.yml             the resolved configuration: algo, env id, env_kwargs, hyperparameters, seed, n_envs,
                           timesteps, vec, device, versions, status, num_timesteps
    hyperparams.yml        the hyperparameters in the input file's layout: --hyperparams it to repeat the run
    model.zip              the final (or interrupted) model, with vecnormalize.pkl
    best_model.zip         the best model of the periodic evaluation, with best_model_vecnormalize.pkl
    checkpoints/           model_<steps>_steps.zip + model_<steps>_steps_vecnormalize.pkl (+ replay buffer)
    evaluations.npz        the periodic evaluation results (SB3's EvalCallback format)
    tb/                    TensorBoard logs: SB3's training scalars, physics/* (per-episode peak swing, residual
                           swing, peak dynamic deflection, RMS cabin acceleration, delivered rate, ...) and
                           reward_terms/* (per-episode sum of every reward term)

Ctrl-C (or SIGTERM) stops at the next env step and saves the model, the normalisation and a checkpoint; a
second Ctrl-C interrupts at once (still saving).  See docs/training.md.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import shlex
import shutil
import signal
import subprocess
import sys
from collections import deque
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent
HYPERPARAMS_DIR = ROOT / "agents" / "hyperparams"
ALGOS = ("ppo", "sac")
OFF_POLICY = ("sac",)
INTERRUPTED = 130  # exit status after Ctrl-C, as a shell reports SIGINT

# Keys of a hyperparameter section that are not constructor arguments of the algorithm.
META_KEYS = ("n_timesteps", "n_envs", "policy", "normalize", "env_kwargs", "env_wrapper", "frame_stack",
             "callback", "vec_env_wrapper", "monitor_kwargs")


# ---------------------------------------------------------------------------------------------------------------
# Argument parsing
def _parse_value(text: str):
    """A command-line value: YAML scalar/list/dict syntax (true, 1e-4, [64, 64], {a: 1}) or a plain string."""
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def parse_key_values(items, what: str) -> dict[str, Any]:
    """``["a=1", "b=x"]`` or one JSON/YAML mapping string -> dict."""
    out: dict[str, Any] = {}
    for item in items or []:
        item = item.strip()
        if item.startswith("{"):
            try:
                value = json.loads(item)
            except ValueError:
                value = _parse_value(item)
            if not isinstance(value, dict):
                raise SystemExit(f"train.py: {what} {item!r} is not a mapping")
            out.update(value)
            continue
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"train.py: {what} {item!r} must be key=value or a JSON object")
        out[key.strip()] = _parse_value(value)
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="train.py", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Hyperparameter files: agents/hyperparams/{ppo,sac}.yml.  Full guide: docs/training.md")
    p.add_argument("--algo", choices=ALGOS, default=None, help="algorithm (default ppo; with --resume: the run's)")
    p.add_argument("--env", default=None, help="Gymnasium env id (default LadleCrane-v0)")
    p.add_argument("--env-kwargs", nargs="+", metavar="K=V", default=None,
                   help="env arguments (key=value pairs or one JSON object), merged over the file's env_kwargs")
    p.add_argument("--timesteps", type=int, default=None, help="total env steps (default: n_timesteps of the file)")
    p.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: n_envs of the file)")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: drawn and recorded)")
    p.add_argument("--vec", choices=("dummy", "subproc", "batched"), default=None,
                   help="vector env: DummyVecEnv (default), SubprocVecEnv, or the batched numba LadleCraneVectorEnv")
    p.add_argument("--hyperparams", type=Path, default=None, help="hyperparameter YAML (default: "
                   "agents/hyperparams/<algo>.yml)")
    p.add_argument("-p", "--param", "--hyperparams-override", dest="params", nargs="+", action="extend",
                   metavar="K=V", default=[], help="override hyperparameters, e.g. -p learning_rate=1e-4 gamma=0.99")
    p.add_argument("--out", type=Path, default=ROOT / "runs", help="parent folder of run folders (default runs/)")
    p.add_argument("--name", default=None, help="run folder name (default <algo>_<timestamp>)")
    p.add_argument("--run-dir", type=Path, default=None, help="exact run folder (overrides --out/--name)")
    p.add_argument("--resume", type=Path, default=None, metavar="RUN",
                   help="continue RUN from its last checkpoint, keeping its step count and TensorBoard run")
    p.add_argument("--eval-freq", type=int, default=None, help="evaluate every N env steps (0: never; "
                   "default 50000)")
    p.add_argument("--eval-episodes", type=int, default=None, help="episodes per evaluation (default 10)")
    p.add_argument("--checkpoint-freq", type=int, default=None, help="checkpoint every N env steps "
                   "(0: only at the end; default 100000)")
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto",
                   help="torch device (auto: cuda when available)")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1: fastest for these "
                   "small MLPs on two cores, see docs/training_benchmark.md)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--verbose", type=int, default=1, choices=(0, 1), help="SB3 console logging")
    p.add_argument("--export", type=Path, default=None, metavar="RUN",
                   help="copy RUN's model into agents/policies/ as the shipped policy (no training)")
    p.add_argument("--export-name", default=None, help="shipped name for --export (default: the run's algo)")
    p.add_argument("--export-model", choices=("final", "best"), default="final",
                   help="which model of RUN to export")
    p.add_argument("--export-dir", type=Path, default=ROOT / "agents" / "policies", help=argparse.SUPPRESS)
    return p


# ---------------------------------------------------------------------------------------------------------------
# Hyperparameters
def default_hyperparams_file(algo: str) -> Path:
    return HYPERPARAMS_DIR / f"{algo}.yml"


def read_hyperparams(path: Path, algo: str, env_id: str) -> dict[str, Any]:
    """The section for ``env_id`` (else ``default``) of an rl-zoo3-style file; a file whose top level is keyed
    by algorithm (``ppo:``, ``sac:``) is entered at ``algo`` first."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise SystemExit(f"train.py: hyperparameter file {path} not found")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise SystemExit(f"train.py: hyperparameter file {path} is not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise SystemExit(f"train.py: hyperparameter file {path} must hold a mapping")
    if algo in data and isinstance(data[algo], dict):
        data = data[algo]
    for key in (env_id, "default"):
        if key in data and isinstance(data[key], dict):
            return dict(data[key])
    raise SystemExit(f"train.py: no section {env_id!r} or 'default' in {path} (sections: {sorted(data)})")


def _restricted_eval(text: str, what: str):
    import torch.nn as nn

    try:
        return eval(text, {"__builtins__": {}}, {"dict": dict, "list": list, "tuple": tuple, "nn": nn,
                                                 "True": True, "False": False, "None": None})
    except Exception as exc:  # noqa: BLE001
        raise SystemExit(f"train.py: cannot read {what} = {text!r}: {exc}") from None


def _schedule(value, what: str):
    from stable_baselines3.common.utils import LinearSchedule

    if isinstance(value, str):
        kind, _, initial = value.partition("_")
        try:
            initial = float(initial)
        except ValueError:
            raise SystemExit(f"train.py: {what} = {value!r}: schedules are written lin_<value>") from None
        if kind != "lin":
            raise SystemExit(f"train.py: {what} = {value!r}: only linear schedules (lin_<value>) are known")
        return LinearSchedule(initial, 0.0, 1.0)
    return float(value)


def _wrapper_specs(spec) -> list[tuple[str, dict]]:
    if spec is None:
        return []
    items = spec if isinstance(spec, list) else [spec]
    out = []
    for item in items:
        if isinstance(item, str):
            out.append((item, {}))
        elif isinstance(item, dict) and len(item) == 1:
            (name, kwargs), = item.items()
            out.append((name, dict(kwargs or {})))
        else:
            raise SystemExit(f"train.py: env_wrapper entry {item!r} must be a class path or {{path: kwargs}}")
    return out


def _import_object(path: str):
    import importlib

    module, _, name = path.rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise SystemExit(f"train.py: cannot import {path!r}: {exc}") from None


class EnvMaker:
    """``gym.make(env_id, **kwargs)`` after importing crane_env (which registers the ids): picklable, so that
    SubprocVecEnv workers (forkserver/spawn) find LadleCrane-v0 too."""

    def __init__(self, env_id: str):
        self.env_id = env_id

    def __call__(self, **kwargs):
        import gymnasium as gym

        import crane_env  # noqa: F401

        return gym.make(self.env_id, **kwargs)


class WrapperChain:
    """Apply a list of (class path, kwargs) wrappers; picklable, for SubprocVecEnv."""

    def __init__(self, specs):
        self.specs = list(specs)

    def __call__(self, env):
        for path, kwargs in self.specs:
            env = _import_object(path)(env, **kwargs)
        return env


def model_kwargs(algo: str, hp: dict[str, Any]) -> dict[str, Any]:
    """Constructor arguments of the algorithm from a hyperparameter section."""
    kwargs = {k: v for k, v in hp.items() if k not in META_KEYS}
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if key in kwargs and not (isinstance(kwargs[key], (int, float)) and kwargs[key] < 0):
            kwargs[key] = _schedule(kwargs[key], key)
    if isinstance(kwargs.get("policy_kwargs"), str):
        kwargs["policy_kwargs"] = _restricted_eval(kwargs["policy_kwargs"], "policy_kwargs")
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    return kwargs


def normalize_kwargs(hp: dict[str, Any]) -> dict[str, Any] | None:
    """VecNormalize arguments (None: no normalisation), gamma taken from the algorithm as rl-zoo3 does."""
    norm = hp.get("normalize", False)
    if isinstance(norm, str):
        norm = _restricted_eval(norm, "normalize")
    if norm is False or norm is None:
        return None
    kwargs = dict(norm) if isinstance(norm, dict) else {}
    if "gamma" in hp:
        kwargs["gamma"] = float(hp["gamma"])
    return kwargs


# ---------------------------------------------------------------------------------------------------------------
# Environments
def make_vec(env_id: str, env_kwargs: dict, n_envs: int, seed: int, vec: str, wrapper_specs,
             vec_wrapper_specs=()) -> Any:
    """A Monitor-wrapped SB3 VecEnv of ``n_envs`` copies (seeded seed, seed+1, ...), with the per-env
    ``env_wrapper`` and then the ``vec_env_wrapper`` chains of the hyperparameters applied."""
    venv = _make_vec(env_id, env_kwargs, n_envs, seed, vec, wrapper_specs)
    for path, kwargs in vec_wrapper_specs:
        venv = _import_object(path)(venv, **kwargs)
    return venv


def _refuse_batched_wrappers(wrapper_specs):
    raise SystemExit("train.py: --vec batched steps all cranes in one kernel call; it cannot apply per-env "
                     f"wrappers (env_wrapper: {[w for w, _ in wrapper_specs]}); use --vec dummy or subproc, or drop "
                     "them with -p env_wrapper=null (without agents.learning.residual_policy.FeedforwardResidual the policy commands "
                     "the acceleration directly: a different recipe)")


def _make_vec(env_id, env_kwargs, n_envs, seed, vec, wrapper_specs):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    import crane_env  # noqa: F401

    wrappers = WrapperChain(wrapper_specs)
    if vec == "batched":
        if wrapper_specs:
            _refuse_batched_wrappers(wrapper_specs)
        try:
            from agents.learning.sb3_vec_env import make_batched_vec_env
        except ImportError as exc:
            raise SystemExit(f"train.py: --vec batched needs agents.learning.sb3_vec_env.make_batched_vec_env ({exc})") from None
        # full_info: the physics logger and reward shaping read the single env's complete info dicts;
        # the adapter already reports Monitor-style episode statistics.
        return make_batched_vec_env(n_envs, seed=seed, env_id=env_id, env_kwargs=env_kwargs, full_info=True)
    if vec == "subproc":
        # Workers ignore SIGINT (inherited through fork/exec): only this process handles Ctrl-C, then closes them.
        old = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            return make_vec_env(EnvMaker(env_id), n_envs=n_envs, seed=seed, env_kwargs=env_kwargs,
                                vec_env_cls=SubprocVecEnv,
                                wrapper_class=wrappers if wrapper_specs else None)
        finally:
            signal.signal(signal.SIGINT, old)
    return make_vec_env(EnvMaker(env_id), n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, vec_env_cls=DummyVecEnv,
                        wrapper_class=wrappers if wrapper_specs else None)


# ---------------------------------------------------------------------------------------------------------------
# Callbacks
def _callbacks():
    """Callback classes (defined lazily so that importing train.py does not import torch)."""
    import numpy as np
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

    class PhysicsLogger(BaseCallback):
        """Per-episode physical metrics from ``info``, logged as ``physics/*``; reward terms as
        ``reward_terms/*`` (episode sums).  Residual swing: RMS swing angle over the episode's last 5 s."""

        def __init__(self, control_dt: float = 0.1, window_s: float = 5.0):
            super().__init__()
            self.window = max(1, int(round(window_s / control_dt)))

        def _on_training_start(self) -> None:
            n = self.training_env.num_envs
            self._peak_swing = [0.0] * n
            self._peak_wdyn = [0.0] * n
            self._cab_sq = [0.0] * n
            self._steps = [0] * n
            self._tail = [deque(maxlen=self.window) for _ in range(n)]
            self._terms: list[dict[str, float]] = [{} for _ in range(n)]

        def _on_step(self) -> bool:
            infos = self.locals["infos"]
            dones = self.locals["dones"]
            for i, info in enumerate(infos):
                th = info.get("swing_angle")
                if th is None:
                    continue
                ath = abs(th)
                if ath > self._peak_swing[i]:
                    self._peak_swing[i] = ath
                wdyn = abs(info["midspan_deflection"] - info["quasi_static_deflection"])
                if wdyn > self._peak_wdyn[i]:
                    self._peak_wdyn[i] = wdyn
                cab = info["cabin_acceleration"]
                self._cab_sq[i] += cab * cab
                self._steps[i] += 1
                self._tail[i].append(th)
                terms = self._terms[i]
                for key, value in info.items():
                    if key.startswith("reward_"):
                        terms[key] = terms.get(key, 0.0) + value
                if dones[i]:
                    self._episode_end(i, info)
            return True

        def _episode_end(self, i: int, info: dict) -> None:
            rec = self.logger.record_mean
            tail = self._tail[i]
            rec("physics/peak_swing_deg", math.degrees(self._peak_swing[i]))
            rec("physics/residual_swing_deg", math.degrees(math.sqrt(sum(t * t for t in tail) / len(tail))))
            rec("physics/peak_dynamic_deflection_mm", 1e3 * self._peak_wdyn[i])
            rec("physics/rms_cabin_acceleration", math.sqrt(self._cab_sq[i] / max(self._steps[i], 1)))
            rec("physics/delivered_rate", float(bool(info.get("delivered", False))))
            rec("physics/episode_time_s", float(info.get("time", float("nan"))))
            rec("physics/final_position_error_m", abs(info.get("target", 0.0) - info.get("trolley_position", 0.0)))
            rec("physics/physics_failure_rate", float("physics_failure" in info))
            for key, value in self._terms[i].items():
                rec("reward_terms/" + key[len("reward_"):], value)
            self._peak_swing[i] = self._peak_wdyn[i] = self._cab_sq[i] = 0.0
            self._steps[i] = 0
            tail.clear()
            self._terms[i] = {}

    class Checkpointer(BaseCallback):
        """Every ``save_freq`` calls: checkpoints/model_<N>_steps.zip (+ _vecnormalize.pkl, + replay buffer)."""

        def __init__(self, save_freq: int, run_dir: Path, verbose: int = 0):
            super().__init__(verbose)
            self.save_freq = save_freq
            self.run_dir = Path(run_dir)

        def _on_step(self) -> bool:
            if self.save_freq > 0 and self.n_calls % self.save_freq == 0:
                save_checkpoint(self.model, self.run_dir, verbose=self.verbose)
            return True

    class StopOnRequest(BaseCallback):
        """Stop training (return False) once ``flag["stop"]`` is set by the SIGINT/SIGTERM handler."""

        def __init__(self, flag: dict):
            super().__init__()
            self.flag = flag

        def _on_step(self) -> bool:
            return not self.flag["stop"]

    class SeededEval(EvalCallback):
        """EvalCallback on the same episodes every time (the eval env is re-seeded), saving the normalisation
        beside the best model, and resumable (best score and past results restored from the run folder)."""

        def __init__(self, eval_env, run_dir: Path, eval_seed: int, **kwargs):
            super().__init__(eval_env, best_model_save_path=str(run_dir), log_path=str(run_dir), **kwargs)
            self.run_dir = Path(run_dir)
            self.eval_seed = eval_seed
            best = self.run_dir / "best.json"
            if best.is_file():
                self.best_mean_reward = float(json.loads(best.read_text())["mean_reward"])
            npz = self.run_dir / "evaluations.npz"
            if npz.is_file():
                with np.load(npz) as data:
                    self.evaluations_timesteps = list(data["timesteps"])
                    self.evaluations_results = [list(r) for r in data["results"]]
                    self.evaluations_length = [list(r) for r in data["ep_lengths"]]

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(self.eval_seed)
            best_before = self.best_mean_reward
            go_on = super()._on_step()
            if self.best_mean_reward > best_before:
                vn = self.model.get_vec_normalize_env()
                if vn is not None:
                    vn.save(str(self.run_dir / "best_model_vecnormalize.pkl"))
                (self.run_dir / "best.json").write_text(json.dumps(
                    {"mean_reward": self.best_mean_reward, "num_timesteps": int(self.num_timesteps)}))
            return go_on

    return PhysicsLogger, Checkpointer, StopOnRequest, SeededEval


def save_checkpoint(model, run_dir: Path, verbose: int = 0) -> Path:
    ck = Path(run_dir) / "checkpoints"
    ck.mkdir(parents=True, exist_ok=True)
    stem = ck / f"model_{model.num_timesteps}_steps"
    model.save(str(stem) + ".zip")
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(stem) + "_vecnormalize.pkl")
    if hasattr(model, "save_replay_buffer") and getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(str(ck / "replay_buffer.pkl"))
        (ck / "replay_buffer.json").write_text(json.dumps({"num_timesteps": int(model.num_timesteps)}))
    if verbose:
        print(f"checkpoint: {stem}.zip")
    return Path(str(stem) + ".zip")


def latest_checkpoint(run_dir: Path) -> tuple[Path, int] | None:
    best = None
    for p in (Path(run_dir) / "checkpoints").glob("model_*_steps.zip"):
        try:
            steps = int(p.stem.split("_")[1])
        except (IndexError, ValueError):
            continue
        if best is None or steps > best[1]:
            best = (p, steps)
    return best


# ---------------------------------------------------------------------------------------------------------------
# Run folder
def versions() -> dict[str, str]:
    from importlib import metadata

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("ladlecrane", "gymnasium", "numpy", "numba", "scipy", "torch", "stable-baselines3", "rl-zoo3"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    try:
        out["git_commit"] = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                                           text=True, timeout=5).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        out["git_commit"] = "unknown"
    return out


def command_line(argv) -> str:
    return " ".join(shlex.quote(a) for a in [sys.executable, str(Path(sys.argv[0])) if argv is None else "train.py",
                                               *(sys.argv[1:] if argv is None else argv)])


def _yaml_dump(data, path: Path) -> None:
    import yaml

    path.write_text(yaml.safe_dump(_plain(data), sort_keys=False, default_flow_style=None))


def _plain(obj):
    """YAML-safe copy (tuples -> lists, numpy scalars -> python)."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        try:
            return obj.item()
        except (TypeError, ValueError):
            pass
    if isinstance(obj, (str, int, float, bool)) or obj is None:
        return obj
    return repr(obj)


def _update_config(run_dir: Path, **changes) -> dict:
    import yaml

    path = run_dir / "config.yml"
    cfg = yaml.safe_load(path.read_text())
    cfg.update(changes)
    _yaml_dump(cfg, path)
    return cfg


# ---------------------------------------------------------------------------------------------------------------
def export_policy(run_dir: Path, name: str | None, which: str, out_dir: Path, command: str = "") -> int:
    """Copy a run's model (+ normalisation) into the shipped-policy folder with a metadata JSON."""
    import yaml

    run_dir = Path(run_dir)
    cfg_path = run_dir / "config.yml"
    if not cfg_path.is_file():
        raise SystemExit(f"train.py --export: {cfg_path} not found (is {run_dir} a train.py run folder?)")
    cfg = yaml.safe_load(cfg_path.read_text())
    stem = "model" if which == "final" else "best_model"
    zip_path = run_dir / f"{stem}.zip"
    pkl = run_dir / ("vecnormalize.pkl" if which == "final" else "best_model_vecnormalize.pkl")
    if not zip_path.is_file():
        raise SystemExit(f"train.py --export: {zip_path} not found")
    name = name or cfg["algo"]
    out_dir.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(zip_path, out_dir / f"{name}.zip")
    if pkl.is_file():
        shutil.copyfile(pkl, out_dir / f"{name}_vecnormalize.pkl")
    elif (out_dir / f"{name}_vecnormalize.pkl").exists():
        (out_dir / f"{name}_vecnormalize.pkl").unlink()
    steps = cfg.get("num_timesteps")
    if which == "best" and (run_dir / "best.json").is_file():
        steps = json.loads((run_dir / "best.json").read_text())["num_timesteps"]
    meta = {
        "name": name, "algo": cfg["algo"], "env_id": cfg["env_id"], "env_kwargs": cfg["env_kwargs"],
        "env_wrapper": cfg["hyperparams"].get("env_wrapper"), "seed": cfg["seed"], "n_envs": cfg["n_envs"],
        "timesteps": cfg["n_timesteps"], "model_num_timesteps": steps, "model": which,
        "command": (run_dir / "command.txt").read_text().strip().splitlines(),
        "hyperparams": cfg["hyperparams"], "versions": cfg["versions"], "run": run_dir.name,
        "export_command": command,
    }
    (out_dir / f"{name}.json").write_text(json.dumps(meta, indent=2) + "\n")
    sizes = {p.name: p.stat().st_size for p in sorted(out_dir.glob(f"{name}*"))}
    print(f"exported {zip_path} -> {out_dir}: " + ", ".join(f"{k} ({v / 1024:.0f} KB)" for k, v in sizes.items()))
    return 0


# ---------------------------------------------------------------------------------------------------------------
def main(argv=None, *, extra_callbacks=None) -> int:
    """Command-line entry point (``argv`` without the program name); returns the exit status.
    ``extra_callbacks``: SB3 callbacks appended to the run's (for tests)."""
    args = build_parser().parse_args(argv)
    if args.export is not None:
        return export_policy(args.export, args.export_name, args.export_model, args.export_dir, command_line(argv))

    now = _dt.datetime.now()
    if args.resume is not None:
        import yaml

        run_dir = Path(args.resume)
        cfg_path = run_dir / "config.yml"
        if not cfg_path.is_file():
            raise SystemExit(f"train.py --resume: {cfg_path} not found (is {run_dir} a train.py run folder?)")
        cfg = yaml.safe_load(cfg_path.read_text())
        fixed = [f"--{flag.replace('_', '-')}" for flag in ("env", "env_kwargs", "n_envs", "seed", "hyperparams")
                 if getattr(args, flag) is not None]
        if args.algo not in (None, cfg["algo"]):
            fixed.append("--algo")
        if fixed:
            raise SystemExit(f"train.py --resume: {', '.join(fixed)} cannot change on resume (the run's config.yml "
                             "fixes it)")
        if args.params:
            raise SystemExit("train.py --resume: -p/--param cannot change on resume")
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            raise SystemExit(f"train.py --resume: no checkpoint in {run_dir / 'checkpoints'}")
        algo, env_id, seed = cfg["algo"], cfg["env_id"], int(cfg["seed"])
        hp = dict(cfg["hyperparams"])
        env_kwargs = dict(cfg["env_kwargs"])
        n_envs = int(cfg["n_envs"])
        vec = args.vec or cfg.get("vec", "dummy")
        total = int(args.timesteps if args.timesteps is not None else cfg["n_timesteps"])
        eval_freq = int(args.eval_freq if args.eval_freq is not None else cfg["eval_freq"])
        eval_episodes = int(args.eval_episodes if args.eval_episodes is not None else cfg["eval_episodes"])
        ckpt_freq = int(args.checkpoint_freq if args.checkpoint_freq is not None else cfg["checkpoint_freq"])
    else:
        algo = args.algo or "ppo"
        env_id = args.env or "LadleCrane-v0"
        hp_file = args.hyperparams or default_hyperparams_file(algo)
        hp = read_hyperparams(hp_file, algo, env_id)
        overrides = parse_key_values(args.params, "-p/--param")
        if "env_kwargs" in overrides:
            raise SystemExit("train.py: set env arguments with --env-kwargs, not -p env_kwargs")
        hp.update(overrides)
        env_kwargs = dict(hp.get("env_kwargs") or {})
        env_kwargs.update(parse_key_values(args.env_kwargs, "--env-kwargs"))
        hp["env_kwargs"] = env_kwargs
        n_envs = int(args.n_envs if args.n_envs is not None else hp.get("n_envs", 1))
        hp["n_envs"] = n_envs
        total = int(args.timesteps if args.timesteps is not None else hp.get("n_timesteps", 1e6))
        hp["n_timesteps"] = total
        seed = int(args.seed) if args.seed is not None else int.from_bytes(os.urandom(4), "little") % (2**31)
        vec = args.vec or "dummy"
        eval_freq = 50_000 if args.eval_freq is None else int(args.eval_freq)
        eval_episodes = 10 if args.eval_episodes is None else int(args.eval_episodes)
        ckpt_freq = 100_000 if args.checkpoint_freq is None else int(args.checkpoint_freq)
        if args.run_dir is not None:
            run_dir = Path(args.run_dir)
        else:
            run_dir = Path(args.out) / (args.name or f"{algo}_{now:%Y%m%d-%H%M%S}")
        if (run_dir / "config.yml").exists():
            raise SystemExit(f"train.py: {run_dir} already holds a run; use --resume {run_dir} or another --name")
    for what, value, low in (("--n-envs", n_envs, 1), ("--timesteps", total, 1), ("--eval-episodes",
                             eval_episodes, 1), ("--threads", args.threads, 1)):
        if value < low:
            raise SystemExit(f"train.py: {what} = {value} must be >= {low}")
    for what, value in (("--eval-freq", eval_freq), ("--checkpoint-freq", ckpt_freq)):
        if value < 0:
            raise SystemExit(f"train.py: {what} = {value} must be >= 0")

    # Heavy imports only now (so --help and config errors are instant).
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, ProgressBarCallback
    from stable_baselines3.common.vec_env import VecNormalize

    cls = {"ppo": PPO, "sac": SAC}[algo]
    if args.device == "cuda" and not torch.cuda.is_available():
        raise SystemExit("train.py: --device cuda but torch sees no CUDA device")
    device = "cuda" if args.device == "cuda" or (args.device == "auto" and torch.cuda.is_available()) else "cpu"
    if device == "cpu":
        torch.set_num_threads(args.threads)

    wrapper_specs = _wrapper_specs(hp.get("env_wrapper"))
    vec_wrapper_specs = _wrapper_specs(hp.get("vec_env_wrapper"))
    if vec == "batched" and wrapper_specs:
        _refuse_batched_wrappers(wrapper_specs)
    mkw = model_kwargs(algo, hp)
    nkw = normalize_kwargs(hp)
    policy = hp.get("policy", "MlpPolicy")

    run_dir.mkdir(parents=True, exist_ok=True)
    cmd = command_line(argv)
    with open(run_dir / "command.txt", "a") as f:
        f.write(cmd + "\n")

    resumed_steps = 0
    env_seed = seed
    if args.resume is not None:
        resumed_steps = ckpt[1]
        env_seed = seed + resumed_steps  # fresh episodes, reproducibly
    venv = make_vec(env_id, env_kwargs, n_envs, env_seed, vec, wrapper_specs, vec_wrapper_specs)
    eval_venv = None
    if eval_freq > 0:
        eval_venv = make_vec(env_id, env_kwargs, 1, seed + 10_000, "dummy", wrapper_specs, vec_wrapper_specs)

    tb_dir = run_dir / "tb"
    tb_name = algo.upper()
    if args.resume is None:
        if nkw is not None:
            venv = VecNormalize(venv, **nkw)
        model = cls(policy, venv, seed=seed, device=device, tensorboard_log=str(tb_dir), verbose=args.verbose,
                    **mkw)
        config = {
            "algo": algo, "env_id": env_id, "env_kwargs": env_kwargs, "seed": seed, "n_envs": n_envs,
            "n_timesteps": total, "vec": vec, "device": device, "torch_threads": args.threads,
            "eval_freq": eval_freq, "eval_episodes": eval_episodes, "checkpoint_freq": ckpt_freq,
            "hyperparams_file": str(args.hyperparams or default_hyperparams_file(algo)),
            "hyperparams": hp, "normalize_kwargs": nkw, "command": cmd, "created": now.isoformat(timespec="seconds"),
            "versions": versions(), "status": "running", "num_timesteps": 0,
        }
        _yaml_dump(config, run_dir / "config.yml")
        _yaml_dump({env_id: hp}, run_dir / "hyperparams.yml")
    else:
        ck_zip, _ = ckpt
        ck_pkl = ck_zip.with_name(ck_zip.stem + "_vecnormalize.pkl")
        if nkw is not None:
            if not ck_pkl.is_file():
                raise SystemExit(f"train.py --resume: {ck_pkl} missing beside the checkpoint {ck_zip}")
            venv = VecNormalize.load(str(ck_pkl), venv)
            venv.training = True
        model = cls.load(str(ck_zip), env=venv, device=device, tensorboard_log=str(tb_dir), verbose=args.verbose)
        rb = run_dir / "checkpoints" / "replay_buffer.pkl"
        if algo in OFF_POLICY and rb.is_file():
            model.load_replay_buffer(str(rb))
        cfg = _update_config(run_dir, status="running", n_timesteps=total,
                             resumed=[*(cfg.get("resumed") or []), {"from_steps": resumed_steps, "command": cmd}])
        print(f"resuming {run_dir} from {ck_zip.name} at step {model.num_timesteps} of {total}")

    if eval_venv is not None and nkw is not None:
        eval_venv = VecNormalize(eval_venv, training=False, norm_reward=False, **{k: v for k, v in nkw.items()
                                                                               if k not in ("training", "norm_reward")})

    PhysicsLogger, Checkpointer, StopOnRequest, SeededEval = _callbacks()
    control_dt = float(env_kwargs.get("control_dt", 0.1))
    stop_flag = {"stop": False}
    cbs = [PhysicsLogger(control_dt), StopOnRequest(stop_flag)]
    if ckpt_freq > 0:
        cbs.append(Checkpointer(max(ckpt_freq // n_envs, 1), run_dir))
    if eval_venv is not None:
        cbs.append(SeededEval(eval_venv, run_dir, seed + 10_000, n_eval_episodes=eval_episodes,
                              eval_freq=max(eval_freq // n_envs, 1), deterministic=True, verbose=args.verbose))
    if not args.no_progress:
        cbs.append(ProgressBarCallback())
    cbs.extend(extra_callbacks or [])

    remaining = total - model.num_timesteps
    if remaining <= 0:
        print(f"{run_dir}: already at step {model.num_timesteps} >= --timesteps {total}; nothing to do")
        venv.close()
        return 0

    def _on_signal(signum, frame):
        if stop_flag["stop"]:
            raise KeyboardInterrupt
        stop_flag["stop"] = True
        print(f"\n{signal.Signals(signum).name}: stopping at the next step and saving (again to abort at once)",
              file=sys.stderr, flush=True)

    in_main_thread = _is_main_thread()
    old_handlers = {}
    if in_main_thread:
        for sig in (signal.SIGINT, signal.SIGTERM):
            old_handlers[sig] = signal.signal(sig, _on_signal)
    interrupted = False
    try:
        model.learn(total_timesteps=remaining, callback=CallbackList(cbs), tb_log_name=tb_name,
                    reset_num_timesteps=args.resume is None, progress_bar=False)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        for sig, handler in old_handlers.items():
            signal.signal(sig, handler)
        for cb in cbs:  # close the progress bar cleanly after an interruption
            if isinstance(cb, ProgressBarCallback) and hasattr(cb, "pbar"):
                cb.pbar.close()
    interrupted = interrupted or stop_flag["stop"]

    model.save(str(run_dir / "model.zip"))
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(run_dir / "vecnormalize.pkl"))
    save_checkpoint(model, run_dir)
    status = "interrupted" if interrupted else "completed"
    _update_config(run_dir, status=status, num_timesteps=int(model.num_timesteps))
    try:
        venv.close()
        if eval_venv is not None:
            eval_venv.close()
    except (EOFError, BrokenPipeError):  # pragma: no cover
        pass
    saved = f"{run_dir / 'model.zip'}" + (f" and {run_dir / 'vecnormalize.pkl'}" if vn is not None else "")
    if interrupted:
        print(f"\ntraining interrupted at step {model.num_timesteps} of {total}: saved {saved} and a checkpoint; "
              f"continue with: python train.py --resume {run_dir}", file=sys.stderr)
        return INTERRUPTED
    print(f"training completed: {model.num_timesteps} steps; saved {saved}")
    return 0


def _is_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


if __name__ == "__main__":
    sys.exit(main())
