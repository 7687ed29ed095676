"""Training runs of ``train.py``: the run folder, its configuration, resuming, and exporting a shipped policy.

    plan = plan_run(algo="ppo", timesteps=200_000, seed=1, run_dir="runs/ppo_seed1")   # checks everything
    status = train(plan)                                  # 0 completed, INTERRUPTED after a stop request
    plan = plan_run(resume="runs/ppo_seed1", timesteps=400_000)
    export_policy("runs/ppo_seed1", "ppo", "best", policies_dir())

:func:`plan_run` resolves a new run (recipe file + overrides) and a resumed one (the run's ``config.yml`` and
its newest readable checkpoint) into the same :class:`RunPlan`, and checks it (the hyperparameter keys, the
env arguments, by building one env) before anything is written: a run that cannot start leaves no folder.
:func:`train` runs a plan, on any thread (signal handlers are installed only on the main thread).
The run folder's layout is described in ``train.py``'s docstring and ``docs/training.md``.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import platform
import shlex
import signal
import subprocess
import sys
import threading
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .hyperparams import (
    ALGOS,
    ConfigError,
    algo_class,
    check_model_kwargs,
    default_hyperparams_file,
    import_object,
    model_kwargs,
    normalize_kwargs,
    read_hyperparams,
    wrapper_specs,
)
from .policy_file import ObservationNormalizer, write_policy_file

__all__ = ["INTERRUPTED", "OFF_POLICY", "EnvMaker", "RunPlan", "WrapperChain", "batched_wrappers", "command_line", "export_model_file", "export_policy",
           "latest_checkpoint", "make_vec", "plan_run", "readable_checkpoint", "stop_on_signals", "train",
           "versions"]

OFF_POLICY = ("sac",)
INTERRUPTED = 130  # exit status after Ctrl-C, as a shell reports SIGINT
DEFAULTS = {"eval_freq": 50_000, "eval_episodes": 10, "checkpoint_freq": 100_000}
_ROOT = Path(__file__).resolve().parents[2]  # for the git commit recorded in config.yml


# ---------------------------------------------------------------------------------------------------------------
# Environments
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
            env = import_object(path)(env, **kwargs)
        return env


def batched_wrappers(env_wrappers, vec_env_wrappers=()) -> tuple[list[tuple[str, dict]], bool]:
    """The VecEnv wrapper chain that ``--vec batched`` applies for a recipe: each per-env ``env_wrapper`` entry
    replaced by its batched equivalent (:data:`agents.learning.vec_wrappers.BATCHED_EQUIVALENTS`, same arguments),
    then the ``vec_env_wrapper`` entries; and whether a wrapper of it sets per-episode reset options (the batched
    env then resets finished envs itself).  A per-env wrapper without an equivalent raises ConfigError."""
    from .vec_wrappers import BATCHED_EQUIVALENTS

    unknown = [path for path, _ in env_wrappers if path not in BATCHED_EQUIVALENTS]
    if unknown:
        raise ConfigError(
            "--vec batched steps all cranes in one kernel call; it applies per-env wrappers only through their "
            f"batched equivalents ({sorted(BATCHED_EQUIVALENTS)}), and there is none for {unknown}; use --vec dummy "
            "or subproc, or name a VecEnv wrapper under vec_env_wrapper instead")
    chain = [(BATCHED_EQUIVALENTS[path], kwargs) for path, kwargs in env_wrappers] + list(vec_env_wrappers)
    resets = any(getattr(import_object(path), "needs_reset_options", False) for path, _ in chain)
    return chain, resets


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored while SubprocVecEnv workers start (they inherit it: only this process handles Ctrl-C, then
    closes them); off the main thread, where signals cannot be set, nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def make_vec(env_id: str, env_kwargs: dict, n_envs: int, seed: int, vec: str, env_wrappers=(),
             vec_env_wrappers=()) -> Any:
    """A Monitor-wrapped SB3 VecEnv of ``n_envs`` copies (seeded seed, seed+1, ...) -- DummyVecEnv, SubprocVecEnv
    or the batched numba env (``vec``) -- with the per-env ``env_wrapper`` and then the ``vec_env_wrapper`` chains
    ((class path, kwargs) lists) applied; batched, the per-env wrappers are replaced by their batched equivalents
    (:func:`batched_wrappers`)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if vec == "batched":
        from .sb3_vec_env import make_batched_vec_env

        vec_env_wrappers, resets = batched_wrappers(env_wrappers, vec_env_wrappers)
        # full_info: the physics logger and reward terms read the single env's complete info dicts;
        # the adapter already reports Monitor-style episode statistics.
        venv = make_batched_vec_env(n_envs, seed=seed, env_id=env_id, env_kwargs=env_kwargs, full_info=True,
                                    adapter_resets=resets)
    else:
        wrapper = WrapperChain(env_wrappers) if env_wrappers else None
        with _sigint_ignored() if vec == "subproc" else contextlib.nullcontext():
            venv = make_vec_env(EnvMaker(env_id), n_envs=n_envs, seed=seed, env_kwargs=env_kwargs,
                                vec_env_cls=SubprocVecEnv if vec == "subproc" else DummyVecEnv, wrapper_class=wrapper)
    for path, kwargs in vec_env_wrappers:
        venv = import_object(path)(venv, **kwargs)
    return venv


def _check_env(env_id: str, env_kwargs: dict, env_wrappers) -> None:
    """Build (and close) one env with its wrappers: a bad env argument fails here, naming it."""
    try:
        env = WrapperChain(env_wrappers)(EnvMaker(env_id)(**env_kwargs))
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"env_kwargs {env_kwargs}: {exc}") from exc
    env.close()


# ---------------------------------------------------------------------------------------------------------------
# Checkpoints
def latest_checkpoint(run_dir: Path) -> tuple[Path, int] | None:
    """The checkpoint with the most steps, ``(checkpoints/model_<N>_steps.zip, N)``, or None."""
    found = _checkpoints(run_dir)
    return found[0] if found else None


def _checkpoints(run_dir: Path) -> list[tuple[Path, int]]:
    """Checkpoints of a run, newest first."""
    out = []
    for p in (Path(run_dir) / "checkpoints").glob("model_*_steps.zip"):
        try:
            out.append((p, int(p.stem.split("_")[1])))
        except (IndexError, ValueError):
            continue
    return sorted(out, key=lambda c: -c[1])


def _checkpoint_problem(zip_path: Path, normalized: bool) -> str | None:
    """Why a checkpoint cannot be resumed from (None: it reads)."""
    try:
        with zipfile.ZipFile(zip_path) as zf:
            bad = zf.testzip()
            if bad is not None:
                return f"entry {bad} is damaged"
            json.loads(zf.read("data").decode("utf-8"))
    except (zipfile.BadZipFile, OSError, KeyError, ValueError) as exc:
        return f"{type(exc).__name__}: {exc}"
    if normalized:
        pkl = zip_path.with_name(zip_path.stem + "_vecnormalize.pkl")
        if not pkl.is_file():
            return f"{pkl.name} missing beside it"
        import pickle

        try:
            with open(pkl, "rb") as f:
                pickle.load(f)  # noqa: S301 - the run's own file
        except Exception as exc:  # noqa: BLE001 - any unpickling failure
            return f"{pkl.name}: {type(exc).__name__}: {exc}"
    return None


def readable_checkpoint(run_dir: Path, normalized: bool, log=None) -> tuple[Path, int]:
    """The newest checkpoint that reads (with its ``_vecnormalize.pkl`` when ``normalized``); each newer one
    that does not is named on ``log`` (default stderr).  Raises ConfigError when none reads."""
    log = sys.stderr if log is None else log
    found = _checkpoints(run_dir)
    if not found:
        raise ConfigError(f"--resume: no checkpoint in {Path(run_dir) / 'checkpoints'}")
    for i, (path, steps) in enumerate(found):
        problem = _checkpoint_problem(path, normalized)
        if problem is None:
            if i:
                print(f"--resume: falling back to {path.name} (step {steps}), the newest readable checkpoint",
                      file=log)
            return path, steps
        print(f"--resume: checkpoint {path} is unreadable ({problem})", file=log)
    raise ConfigError(f"--resume: no readable checkpoint in {Path(run_dir) / 'checkpoints'}")


# ---------------------------------------------------------------------------------------------------------------
# The run plan
@dataclass
class RunPlan:
    """Everything a run needs, resolved and checked (:func:`plan_run`)."""

    algo: str
    env_id: str
    env_kwargs: dict
    hyperparams: dict
    hyperparams_file: str
    n_envs: int
    timesteps: int
    seed: int
    vec: str
    eval_freq: int
    eval_episodes: int
    checkpoint_freq: int
    run_dir: Path
    device: str
    threads: int = 1
    verbose: int = 1
    progress: bool = True
    command: str = ""
    checkpoint: tuple[Path, int] | None = None  # resuming from (model zip, steps)
    config: dict = field(default_factory=dict)  # the run's config.yml when resuming

    @property
    def env_wrappers(self):
        return wrapper_specs(self.hyperparams.get("env_wrapper"))

    @property
    def vec_env_wrappers(self):
        return wrapper_specs(self.hyperparams.get("vec_env_wrapper"), "vec_env_wrapper")


def _at_least(what: str, value: int, low: int) -> int:
    if value < low:
        raise ConfigError(f"{what} = {value} must be >= {low}")
    return int(value)


def _device(device: str) -> str:
    import torch

    if device == "cuda" and not torch.cuda.is_available():
        raise ConfigError("--device cuda but torch sees no CUDA device")
    return "cuda" if device == "cuda" or (device == "auto" and torch.cuda.is_available()) else "cpu"


def plan_run(*, algo: str | None = None, env: str | None = None, env_kwargs: dict | None = None,
             timesteps: int | None = None, n_envs: int | None = None, seed: int | None = None,
             vec: str | None = None, hyperparams: Path | None = None, params: dict | None = None,
             out: Path = Path("runs"), name: str | None = None, run_dir: Path | None = None,
             resume: Path | None = None, eval_freq: int | None = None, eval_episodes: int | None = None,
             checkpoint_freq: int | None = None, device: str = "auto", threads: int = 1, verbose: int = 1,
             progress: bool = True, command: str = "", log=None) -> RunPlan:
    """Resolve and check a new run, or with ``resume`` (a run folder) the continuation of one.  The arguments
    are train.py's options (``env_kwargs`` and ``params`` already parsed to dicts).  Raises ConfigError."""
    if resume is not None:
        run_dir = Path(resume)
        cfg_path = run_dir / "config.yml"
        if not cfg_path.is_file():
            raise ConfigError(f"--resume: {cfg_path} not found (is {run_dir} a train.py run folder?)")
        cfg = yaml.safe_load(cfg_path.read_text())
        fixed = [f"--{flag.replace('_', '-')}" for flag, value in (("env", env), ("env_kwargs", env_kwargs),
                 ("n_envs", n_envs), ("seed", seed), ("hyperparams", hyperparams)) if value is not None]
        if algo not in (None, cfg["algo"]):
            fixed.append("--algo")
        if fixed:
            raise ConfigError(f"--resume: {', '.join(fixed)} cannot change on resume (the run's config.yml fixes it)")
        if params:
            raise ConfigError("--resume: -p/--param cannot change on resume")
        hp = dict(cfg["hyperparams"])
        plan = RunPlan(
            algo=cfg["algo"], env_id=cfg["env_id"], env_kwargs=dict(cfg["env_kwargs"]), hyperparams=hp,
            hyperparams_file=str(cfg.get("hyperparams_file", "")), n_envs=int(cfg["n_envs"]),
            timesteps=int(cfg["n_timesteps"] if timesteps is None else timesteps), seed=int(cfg["seed"]),
            vec=vec or cfg.get("vec", "dummy"),
            eval_freq=int(cfg["eval_freq"] if eval_freq is None else eval_freq),
            eval_episodes=int(cfg["eval_episodes"] if eval_episodes is None else eval_episodes),
            checkpoint_freq=int(cfg["checkpoint_freq"] if checkpoint_freq is None else checkpoint_freq),
            run_dir=run_dir, device=device, config=cfg)
        plan.checkpoint = readable_checkpoint(run_dir, normalize_kwargs(hp) is not None, log=log)
    else:
        algo = algo or "ppo"
        if algo not in ALGOS:
            raise ConfigError(f"--algo = {algo!r} must be one of {list(ALGOS)}")
        env_id = env or "LadleCrane-v0"
        hp_file = Path(hyperparams) if hyperparams is not None else default_hyperparams_file(algo)
        hp = read_hyperparams(hp_file, algo, env_id)
        params = dict(params or {})
        if "env_kwargs" in params:
            raise ConfigError("set env arguments with --env-kwargs, not -p env_kwargs")
        hp.update(params)
        hp["env_kwargs"] = {**(hp.get("env_kwargs") or {}), **(env_kwargs or {})}
        hp["n_envs"] = int(n_envs if n_envs is not None else hp.get("n_envs", 1))
        hp["n_timesteps"] = int(timesteps if timesteps is not None else hp.get("n_timesteps", 1e6))
        if run_dir is None:
            run_dir = Path(out) / (name or f"{algo}_{_dt.datetime.now():%Y%m%d-%H%M%S}")
        run_dir = Path(run_dir)
        if (run_dir / "config.yml").exists():
            raise ConfigError(f"{run_dir} already holds a run; use --resume {run_dir} or another --name")
        plan = RunPlan(
            algo=algo, env_id=env_id, env_kwargs=hp["env_kwargs"], hyperparams=hp, hyperparams_file=str(hp_file),
            n_envs=hp["n_envs"], timesteps=hp["n_timesteps"],
            seed=int(seed) if seed is not None else int.from_bytes(os.urandom(4), "little") % (2**31),
            vec=vec or "dummy", eval_freq=DEFAULTS["eval_freq"] if eval_freq is None else int(eval_freq),
            eval_episodes=DEFAULTS["eval_episodes"] if eval_episodes is None else int(eval_episodes),
            checkpoint_freq=DEFAULTS["checkpoint_freq"] if checkpoint_freq is None else int(checkpoint_freq),
            run_dir=run_dir, device=device)
    plan.threads, plan.verbose, plan.progress, plan.command = int(threads), int(verbose), bool(progress), command
    _at_least("--n-envs", plan.n_envs, 1)
    _at_least("--timesteps", plan.timesteps, 1)
    _at_least("--eval-episodes", plan.eval_episodes, 1)
    _at_least("--threads", plan.threads, 1)
    _at_least("--eval-freq", plan.eval_freq, 0)
    _at_least("--checkpoint-freq", plan.checkpoint_freq, 0)
    if plan.vec not in ("dummy", "subproc", "batched"):
        raise ConfigError(f"--vec = {plan.vec!r} must be one of ['dummy', 'subproc', 'batched']")
    if plan.vec == "batched":
        batched_wrappers(plan.env_wrappers, plan.vec_env_wrappers)
    plan.vec_env_wrappers  # noqa: B018 - parses the entries (a ConfigError names a bad one)
    check_model_kwargs(plan.algo, model_kwargs(plan.algo, plan.hyperparams))
    normalize_kwargs(plan.hyperparams)
    _check_env(plan.env_id, plan.env_kwargs, plan.env_wrappers)
    plan.device = _device(plan.device)
    return plan


# ---------------------------------------------------------------------------------------------------------------
# Running a plan
@contextlib.contextmanager
def stop_on_signals(event: threading.Event):
    """On the main thread: SIGINT/SIGTERM set ``event`` (training stops at the next step and saves), a second
    one raises KeyboardInterrupt (still saving); the old handlers come back afterwards.  Elsewhere: nothing
    (signals go to the main thread; set ``event`` to stop)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def _on_signal(signum, frame):
        if event.is_set():
            raise KeyboardInterrupt
        event.set()
        print(f"\n{signal.Signals(signum).name}: stopping at the next step and saving (again to abort at once)",
              file=sys.stderr, flush=True)

    old = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def train(plan: RunPlan, *, extra_callbacks=(), stop: threading.Event | None = None) -> int:
    """Run ``plan`` (new or resumed): 0 when it completes (or had nothing to do), :data:`INTERRUPTED` when a
    stop was requested (``stop`` set, SIGINT/SIGTERM, KeyboardInterrupt).  The model, the normalisation and a
    checkpoint are saved either way.  ``extra_callbacks``: SB3 callbacks appended to the run's."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    if plan.device == "cpu":
        torch.set_num_threads(plan.threads)
    cls = algo_class(plan.algo)
    nkw = normalize_kwargs(plan.hyperparams)
    resumed_steps = plan.checkpoint[1] if plan.checkpoint else 0
    # (a resumed run gets fresh episodes, reproducibly)
    venv = make_vec(plan.env_id, plan.env_kwargs, plan.n_envs, plan.seed + resumed_steps, plan.vec,
                    plan.env_wrappers, plan.vec_env_wrappers)
    eval_venv = None
    try:
        if plan.eval_freq > 0:
            # (batched training evaluates on the batched env too: its VecEnv wrappers may need it)
            eval_venv = make_vec(plan.env_id, plan.env_kwargs, 1, plan.seed + 10_000,
                                 "batched" if plan.vec == "batched" else "dummy", plan.env_wrappers,
                                 plan.vec_env_wrappers)
            if nkw is not None:
                eval_venv = VecNormalize(eval_venv, training=False, norm_reward=False,
                                         **{k: v for k, v in nkw.items() if k not in ("training", "norm_reward")})
        return _learn(plan, cls, nkw, resumed_steps, venv, eval_venv, extra_callbacks, stop)
    finally:  # whatever happens (a finished run, an interruption, an error), the envs' workers are stopped
        _close(venv, eval_venv)


def _learn(plan: RunPlan, cls, nkw, resumed_steps, venv, eval_venv, extra_callbacks, stop) -> int:
    """train()'s run on its envs (which train() closes)."""
    from stable_baselines3.common.callbacks import CallbackList, ProgressBarCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from .callbacks import Checkpointer, PhysicsLogger, SeededEval, StopOnRequest, describe_model_file, save_checkpoint

    run_dir = plan.run_dir
    tb = {"tensorboard_log": str(run_dir / "tb"), "verbose": plan.verbose, "device": plan.device}
    if plan.checkpoint is None:
        if nkw is not None:
            venv = VecNormalize(venv, **nkw)
        model = cls(plan.hyperparams.get("policy", "MlpPolicy"), venv, seed=plan.seed,
                    **tb, **model_kwargs(plan.algo, plan.hyperparams))
    else:
        ck_zip = plan.checkpoint[0]
        if nkw is not None:
            venv = VecNormalize.load(str(ck_zip.with_name(ck_zip.stem + "_vecnormalize.pkl")), venv)
            venv.training = True
        model = cls.load(str(ck_zip), env=venv, **tb)
        rb = run_dir / "checkpoints" / "replay_buffer.pkl"
        if plan.algo in OFF_POLICY and rb.is_file():
            model.load_replay_buffer(str(rb))

    # The run folder is written only now that the run can start.
    run_dir.mkdir(parents=True, exist_ok=True)
    with open(run_dir / "command.txt", "a") as f:
        f.write(plan.command + "\n")
    if plan.checkpoint is None:
        config = {
            "algo": plan.algo, "env_id": plan.env_id, "env_kwargs": plan.env_kwargs, "seed": plan.seed,
            "n_envs": plan.n_envs, "n_timesteps": plan.timesteps, "vec": plan.vec, "device": plan.device,
            "torch_threads": plan.threads, "eval_freq": plan.eval_freq, "eval_episodes": plan.eval_episodes,
            "checkpoint_freq": plan.checkpoint_freq, "hyperparams_file": plan.hyperparams_file,
            "hyperparams": plan.hyperparams, "normalize_kwargs": nkw, "command": plan.command,
            "created": _dt.datetime.now().isoformat(timespec="seconds"), "versions": versions(),
            "status": "running", "num_timesteps": 0,
        }
        _yaml_dump(config, run_dir / "config.yml")
        _yaml_dump({plan.env_id: plan.hyperparams}, run_dir / "hyperparams.yml")
    else:
        _update_config(run_dir, status="running", n_timesteps=plan.timesteps,
                       resumed=[*(plan.config.get("resumed") or []),
                                {"from_steps": resumed_steps, "command": plan.command}])
        print(f"resuming {run_dir} from {plan.checkpoint[0].name} at step {model.num_timesteps} of {plan.timesteps}")

    stop = stop if stop is not None else threading.Event()
    cbs = [PhysicsLogger(float(plan.env_kwargs.get("control_dt", 0.1))), StopOnRequest(stop)]
    if plan.checkpoint_freq > 0:
        cbs.append(Checkpointer(max(plan.checkpoint_freq // plan.n_envs, 1), run_dir))
    if eval_venv is not None:
        cbs.append(SeededEval(eval_venv, run_dir, plan.seed + 10_000, n_eval_episodes=plan.eval_episodes,
                              eval_freq=max(plan.eval_freq // plan.n_envs, 1), deterministic=True,
                              verbose=plan.verbose))
    if plan.progress:
        cbs.append(ProgressBarCallback())
    cbs.extend(extra_callbacks or [])

    remaining = plan.timesteps - model.num_timesteps
    if remaining <= 0:
        print(f"{run_dir}: already at step {model.num_timesteps} >= --timesteps {plan.timesteps}; nothing to do")
        return 0
    interrupted = False
    try:
        with stop_on_signals(stop):
            model.learn(total_timesteps=remaining, callback=CallbackList(cbs), tb_log_name=plan.algo.upper(),
                        reset_num_timesteps=plan.checkpoint is None, progress_bar=False)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        for cb in cbs:  # close the progress bar cleanly after an interruption
            if isinstance(cb, ProgressBarCallback) and hasattr(cb, "pbar"):
                cb.pbar.close()
    interrupted = interrupted or stop.is_set()

    model.save(str(run_dir / "model.zip"))
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(run_dir / "vecnormalize.pkl"))
    _update_config(run_dir, status="interrupted" if interrupted else "completed",
                   num_timesteps=int(model.num_timesteps))
    describe_model_file(run_dir / "model.zip", run_dir, vn)
    save_checkpoint(model, run_dir)
    saved = f"{run_dir / 'model.zip'}" + (f" and {run_dir / 'vecnormalize.pkl'}" if vn is not None else "")
    if interrupted:
        print(f"\ntraining interrupted at step {model.num_timesteps} of {plan.timesteps}: saved {saved} and a "
              f"checkpoint; continue with: python train.py --resume {run_dir}", file=sys.stderr)
        return INTERRUPTED
    print(f"training completed: {model.num_timesteps} steps; saved {saved}")
    return 0


def _close(*venvs) -> None:
    for venv in venvs:
        if venv is not None:
            with contextlib.suppress(EOFError, BrokenPipeError):
                venv.close()


# ---------------------------------------------------------------------------------------------------------------
# Run folder files
def versions() -> dict[str, str]:
    """Versions of Python, the platform, the libraries and the git commit, for config.yml."""
    from importlib import metadata

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("ladlecrane", "gymnasium", "numpy", "numba", "scipy", "torch", "stable-baselines3", "rl-zoo3"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    try:
        out["git_commit"] = subprocess.run(["git", "-C", str(_ROOT), "rev-parse", "HEAD"], capture_output=True,
                                           text=True, timeout=5).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        out["git_commit"] = "unknown"
    return out


def command_line(argv, program: str = "train.py") -> str:
    """The command line to record: ``sys.argv`` when ``argv`` is None, else ``program`` with ``argv``."""
    return " ".join(shlex.quote(a) for a in [sys.executable, str(Path(sys.argv[0])) if argv is None else program,
                                               *(sys.argv[1:] if argv is None else argv)])


def _yaml_dump(data, path: Path) -> None:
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
    path = run_dir / "config.yml"
    cfg = yaml.safe_load(path.read_text())
    cfg.update(changes)
    _yaml_dump(cfg, path)
    return cfg


# ---------------------------------------------------------------------------------------------------------------
# Export
def export_policy(run_dir: Path, name: str | None, which: str, out_dir: Path, command: str = "") -> Path:
    """Write a run's model as the shipped policy ``out_dir/NAME.zip``: one self-describing file with the
    metadata and the observation statistics in its ``ladlecrane.json`` entry (:mod:`agents.learning.policy_file`).
    ``which``: "final" (model.zip) or "best" (best_model.zip).  Returns the file written."""
    run_dir = Path(run_dir)
    cfg_path = run_dir / "config.yml"
    if not cfg_path.is_file():
        raise ConfigError(f"--export: {cfg_path} not found (is {run_dir} a train.py run folder?)")
    cfg = yaml.safe_load(cfg_path.read_text())
    if which not in ("final", "best"):
        raise ConfigError(f"--export-model = {which!r} must be 'final' or 'best'")
    stem = "model" if which == "final" else "best_model"
    zip_path = run_dir / f"{stem}.zip"
    pkl = run_dir / ("vecnormalize.pkl" if which == "final" else "best_model_vecnormalize.pkl")
    if not zip_path.is_file():
        raise ConfigError(f"--export: {zip_path} not found")
    if not pkl.is_file() and normalize_kwargs(cfg["hyperparams"]) is not None:
        raise ConfigError(f"--export: {pkl} not found (the run trained under VecNormalize)")
    name = name or cfg["algo"]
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
    out = export_model_file(zip_path, pkl if pkl.is_file() else None, meta, Path(out_dir) / f"{name}.zip")
    print(f"exported {zip_path} -> {out} ({out.stat().st_size / 1024:.0f} KB)")
    return out


def export_model_file(zip_path: Path, vecnormalize_pkl: Path | None, metadata: dict, out_zip: Path) -> Path:
    """``out_zip``: the SB3 model ``zip_path`` with ``metadata`` and the observation statistics of the pickled
    VecNormalize ``vecnormalize_pkl`` (None: raw observations) in its ``ladlecrane.json`` entry; the companion
    files of an older export beside ``out_zip`` (``NAME_vecnormalize.pkl``, ``NAME.json``) are removed."""
    import pickle

    normalizer = None
    if vecnormalize_pkl is not None:
        with open(vecnormalize_pkl, "rb") as f:
            normalizer = ObservationNormalizer.from_vecnormalize(pickle.load(f))  # noqa: S301 - the run's own file
    out = write_policy_file(zip_path, out_zip, metadata, normalizer)
    for old in (out.with_name(f"{out.stem}_vecnormalize.pkl"), out.with_suffix(".json")):
        old.unlink(missing_ok=True)
    return out
