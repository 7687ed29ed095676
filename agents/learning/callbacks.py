"""SB3 callbacks of train.py's runs: physical metrics in TensorBoard, checkpoints, stop on request, and the
periodic evaluation on fixed episodes."""

from __future__ import annotations

import json
import math
import threading
from collections import deque
from pathlib import Path

import numpy as np
import yaml
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

from .policy_file import ObservationNormalizer, write_policy_file

__all__ = ["Checkpointer", "PhysicsLogger", "SeededEval", "StopOnRequest", "describe_model_file", "save_checkpoint"]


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
    """Stop training (return False) at the next step once ``event`` is set (by the SIGINT/SIGTERM handler of
    :func:`agents.learning.experiment.stop_on_signals`, or by any thread)."""

    def __init__(self, event: threading.Event):
        super().__init__()
        self.event = event

    def _on_step(self) -> bool:
        return not self.event.is_set()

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
            describe_model_file(self.run_dir / "best_model.zip", self.run_dir, vn)
            (self.run_dir / "best.json").write_text(json.dumps(
                {"mean_reward": self.best_mean_reward, "num_timesteps": int(self.num_timesteps)}))
        return go_on


def describe_model_file(zip_path: Path, run_dir: Path, vn) -> None:
    """Make a model file of a run folder self-describing: the run's config.yml as metadata and the current
    observation statistics of ``vn`` (None: raw observations) in its ``ladlecrane.json`` entry, so that a copy
    of the file alone loads and predicts right (:func:`agents.learning.policy.load_policy`)."""
    cfg_path = Path(run_dir) / "config.yml"
    metadata = yaml.safe_load(cfg_path.read_text()) if cfg_path.is_file() else {}
    normalizer = None if vn is None else ObservationNormalizer.from_vecnormalize(vn)
    write_policy_file(Path(zip_path), Path(zip_path), metadata or {}, normalizer)


def save_checkpoint(model, run_dir: Path, verbose: int = 0) -> Path:
    ck = Path(run_dir) / "checkpoints"
    ck.mkdir(parents=True, exist_ok=True)
    stem = ck / f"model_{model.num_timesteps}_steps"
    model.save(str(stem) + ".zip")
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(stem) + "_vecnormalize.pkl")
    describe_model_file(Path(str(stem) + ".zip"), run_dir, vn)
    if hasattr(model, "save_replay_buffer") and getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(str(ck / "replay_buffer.pkl"))
        (ck / "replay_buffer.json").write_text(json.dumps({"num_timesteps": int(model.num_timesteps)}))
    if verbose:
        print(f"checkpoint: {stem}.zip")
    return Path(str(stem) + ".zip")
