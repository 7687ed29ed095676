"""Run controllers on scenarios at a fine physics step and record every physics step.

The cabin metrics need the physics at a fine step: the env is stepped with its control period equal to the
physics step (``physics_dt``, 0.002 s in ``evaluate.py``) and each controller's action is held for the control
period it was built for (``control_dt``, 0.1 s), which reproduces exactly an env with that control_dt and
physics_dt while recording every physics step.  Episodes run to a fixed horizon with
``terminate_on_delivery=False``, so the swing left after stopping is measured.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from crane_env.envs.env import LadleCraneEnv
from crane_env.envs.vector_env import LadleCraneVectorEnv
from crane_env.physics.params import CraneParams
from crane_env.physics.profiles import TrapezoidalProfile
from crane_env.physics.simulate import simulate

from .metrics import METRIC_UNITS, EpisodeHistory, episode_metrics, history_from_simulation, summarise
from .scenarios import CONTROL_DT, NOMINAL

__all__ = ["RECORD_KEYS", "Evaluation", "evaluate", "hold_steps", "physics_dt_check", "run_episode", "run_episodes"]

#: The ``info`` keys recorded at every physics step (the fields of :class:`EpisodeHistory`, ``time`` first).
RECORD_KEYS = ("time", "trolley_position", "trolley_velocity", "trolley_acceleration", "swing_angle", "swing_rate",
               "payload_position", "midspan_deflection", "quasi_static_deflection", "cabin_acceleration")
def hold_steps(control_dt: float, physics_dt: float) -> int:
    """Physics steps per control period; ValueError unless ``physics_dt`` divides ``control_dt``."""
    hold = int(round(control_dt / physics_dt))
    if hold < 1 or abs(hold * physics_dt - control_dt) > 1e-9 * control_dt:
        raise ValueError(f"physics_dt = {physics_dt!r} s must divide the control period {control_dt!r} s")
    return hold


def _fine_env_kwargs(env_kwargs, physics_dt, horizon) -> dict:
    kw = dict(env_kwargs or {})
    kw.update(control_dt=physics_dt, physics_dt=physics_dt, episode_time_limit=horizon,
              terminate_on_delivery=False)
    return kw


def _history(rec: np.ndarray, target: float, rope_length: float, gravity: float) -> EpisodeHistory:
    cols = {k: np.ascontiguousarray(v, dtype=float) for k, v in zip(RECORD_KEYS, rec)}  # copies of views
    t = cols.pop("time")
    return EpisodeHistory(t=t, target=target, rope_length=rope_length, gravity=gravity, **cols)


def run_episode(controller, scenario: dict, *, env_kwargs: dict | None = None, control_dt: float = CONTROL_DT,
                physics_dt: float = 0.002, horizon: float = 90.0):
    """Run ``controller`` on one scenario to the fixed ``horizon`` in a ``LadleCraneEnv``; returns
    (EpisodeHistory, physics_failure name or None).

    The env steps one physics step at a time (control_dt = physics_dt) and the action is held for
    ``control_dt``, so every physics step is recorded.  After a physics failure the history stops at the last
    good state."""
    hold = hold_steps(control_dt, physics_dt)
    env = LadleCraneEnv(**_fine_env_kwargs(env_kwargs, physics_dt, horizon))
    obs, info = env.reset(options=scenario)
    rows = [[info[k] for k in RECORD_KEYS]]
    state = None
    action = None
    failure = None
    for k in range(env.max_episode_steps):
        if k % hold == 0:
            action, state = controller.predict(obs, state=state, episode_start=np.array([k == 0]),
                                               deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        if "physics_failure" in info:
            failure = info["physics_failure"]
            break
        rows.append([info[key] for key in RECORD_KEYS])
        if terminated or truncated:
            break
    env.close()
    hist = _history(np.array(rows, dtype=float).T, float(info["target"]), float(info["pendulum_length"]),
                    env.episode_params.gravity)
    return hist, failure


def _run_batch(controller, chunk: list[dict], kw: dict, hold: int):
    """The episodes of ``chunk`` side by side in one vector env; yields (history, failure) in order."""
    b = len(chunk)
    # Serial kernel: the evaluation keeps to one core (the parallel one gives identical numbers).
    venv = LadleCraneVectorEnv(b, parallel_threshold=10**9, **kw)
    obs, info = venv.reset(options=list(chunk))
    n_steps = venv.config.max_episode_steps
    rec = np.empty((len(RECORD_KEYS), n_steps + 1, b))
    for j, key in enumerate(RECORD_KEYS):
        rec[j, 0] = info[key]
    end = np.full(b, n_steps + 1)
    failure = [None] * b
    alive = np.ones(b, dtype=bool)
    state = None
    action = None
    starts = np.ones(b, dtype=bool)
    for k in range(n_steps):
        if k % hold == 0:
            action, state = controller.predict(obs, state=state, episode_start=starts, deterministic=True)
            starts = np.zeros(b, dtype=bool)
        obs, _, terminated, truncated, info = venv.step(action)
        for j, key in enumerate(RECORD_KEYS):
            rec[j, k + 1] = info[key]
        done = (terminated | truncated) & alive
        if done.any():
            fails = info.get("physics_failure")
            for i in np.flatnonzero(done):
                if fails is not None and fails[i] is not None:
                    failure[i] = str(fails[i])
                    end[i] = k + 1  # the failed step's row repeats the last good state: drop it
                else:
                    end[i] = k + 2
            alive &= ~done
            if not alive.any():
                break
    gravity = venv.params.gravity
    targets = venv.episode_targets
    ropes = [p.rope_length for p in venv.episode_params]
    venv.close()
    for i in range(b):
        yield _history(rec[:, :end[i], i], float(targets[i]), ropes[i], gravity), failure[i]


def run_episodes(controller, scenarios: list[dict], *, env_kwargs: dict | None = None,
                 control_dt: float = CONTROL_DT, physics_dt: float = 0.002, horizon: float = 90.0,
                 batch: int = 16):
    """:func:`run_episode` for many scenarios, ``batch`` at a time in one ``LadleCraneVectorEnv`` (the same
    kernel, bit for bit; the controller sees a batch of observations).  Yields (history, failure) in the order
    of ``scenarios``."""
    hold = hold_steps(control_dt, physics_dt)
    kw = _fine_env_kwargs(env_kwargs, physics_dt, horizon)
    step = max(1, int(batch))
    for lo in range(0, len(scenarios), step):
        chunk = scenarios[lo:lo + step]
        if len(chunk) == 1:
            yield run_episode(controller, chunk[0], env_kwargs=env_kwargs, control_dt=control_dt,
                              physics_dt=physics_dt, horizon=horizon)
        else:
            yield from _run_batch(controller, chunk, kw, hold)


def physics_dt_check(physics_dt: float, horizon: float) -> dict:
    """How far the cabin and deflection metrics at ``physics_dt`` are from those at physics_dt / 4: the paper's
    1.2 m/s trapezoid on the nominal move through ``simulate`` (the same model and integrator as the env).
    Returns {metric: relative difference}."""
    profile = TrapezoidalProfile(NOMINAL["start"], NOMINAL["target"], 1.2, 5.0)
    ms = [episode_metrics(history_from_simulation(simulate(CraneParams(), profile, t_end=horizon, dt=dt),
                                                  NOMINAL["target"])) for dt in (physics_dt, physics_dt / 4.0)]
    keys = ("peak_cabin_acceleration", "rms_cabin_acceleration", "iso_wk_rms_cabin_acceleration",
            "dynamic_midspan_deflection", "peak_swing", "residual_swing")
    return {k: ms[0][k] / ms[1][k] - 1.0 for k in keys}


@dataclass
class Evaluation:
    """The results of :func:`evaluate`: one metrics row per episode, grouped by scenario kind."""

    names: list                 # the controllers, in the order they ran
    rows: list                  # every episode's row (controller, scenario, episode, seed, scenario keys, failure, metrics)
    nominal_rows: list          # the nominal move's row per controller
    nominal_histories: dict     # {controller: EpisodeHistory of the nominal move}
    sweep_rows: dict            # {controller: rows of the rope sweep}
    per_episode: dict           # {controller: rows of the randomised set}
    failures: list              # (controller, scenario kind, episode, physics failure)
    wall_time: float            # [s]

    def summary(self) -> dict:
        """{controller: {metric: :func:`summarise` over the randomised set}}."""
        return {name: {m: summarise([r[m] for r in self.per_episode[name]]) for m in METRIC_UNITS}
                for name in self.names}


def evaluate(entries, scenarios: list[dict], sweep: list[dict], *, seed: int, physics_dt: float, horizon: float,
             batch: int = 16, log=None) -> Evaluation:
    """Run every :class:`~agents.evaluation.entries.Entry` on the nominal move, the rope ``sweep`` and the
    randomised ``scenarios`` (paired: each controller the same ones); ``log(text)`` hears each controller's
    wall time."""
    t_start = time.perf_counter()
    ev = Evaluation([e.name for e in entries], [], [], {}, {}, {}, [], 0.0)
    runs = [("nominal", -1, dict(NOMINAL))] + [("rope_sweep", i, s) for i, s in enumerate(sweep)] + \
        [("random", i, s) for i, s in enumerate(scenarios)]
    for e in entries:
        t0 = time.perf_counter()
        ev.per_episode[e.name] = []
        ev.sweep_rows[e.name] = []
        results = run_episodes(e.predictor, [sc for _, _, sc in runs], env_kwargs=e.env_kwargs,
                               control_dt=e.control_dt, physics_dt=physics_dt, horizon=horizon, batch=batch)
        for (kind, idx, sc), (hist, failure) in zip(runs, results):
            row = {"controller": e.name, "scenario": kind, "episode": idx, "seed": seed, **sc,
                   "physics_failure": failure or "", **episode_metrics(hist)}
            ev.rows.append(row)
            if failure:
                ev.failures.append((e.name, kind, idx, failure))
            if kind == "nominal":
                ev.nominal_histories[e.name] = hist
                ev.nominal_rows.append(row)
            elif kind == "rope_sweep":
                ev.sweep_rows[e.name].append(row)
            else:
                ev.per_episode[e.name].append(row)
        if log is not None:
            log(f"[{e.name}] {len(runs)} episodes in {time.perf_counter() - t0:.1f} s")
    ev.wall_time = time.perf_counter() - t_start
    return ev
