"""Write ``ideal_crane.npz``: the ideal crane's results as the code gave them before the field conditions.

Generated once, at commit d422ca8 (before hoisting, the drive model, sensors and disturbances existed), by::

    python tests/reference/make_reference.py

``tests/test_field_physics.py`` checks that the code of today, with every field condition off, reproduces these
arrays bit for bit.  Regenerate only when a change of the ideal crane's physics is intended (and say so).
"""

from __future__ import annotations

import pathlib

import gymnasium as gym
import numpy as np

import crane_env  # noqa: F401  (registers the envs)
from crane_env import CraneParams, TrapezoidalProfile, simulate

OUT = pathlib.Path(__file__).with_name("ideal_crane.npz")


def episode(env_id: str, steps: int, seed: int, keys=None, **env_kwargs) -> dict[str, np.ndarray]:
    """A seeded random-action run of the single env (resets included); ``keys``: the float info keys to record
    (default: all of them); ``env_kwargs``: env arguments (the test passes ``fast_trig=False``, the reference's
    C-library sine and cosine)."""
    env = gym.make(env_id, **env_kwargs)
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    if keys is None:
        keys = sorted(k for k, v in info.items() if isinstance(v, float))
    keys = [str(k) for k in keys]
    rows_obs, rows_rew, rows_info = [obs], [], []
    for _ in range(steps):
        obs, rew, term, trunc, info = env.step(rng.uniform(-1.0, 1.0, size=1).astype(np.float32))
        rows_obs.append(obs)
        rows_rew.append(rew)
        rows_info.append([info[k] for k in keys])
        if term or trunc:
            obs, info = env.reset()
            rows_obs.append(obs)
    return {"obs": np.array(rows_obs), "reward": np.array(rows_rew), "info": np.array(rows_info),
            "info_keys": np.array(keys)}


def vector(env_id: str, num_envs: int, steps: int, seed: int, **env_kwargs) -> dict[str, np.ndarray]:
    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **env_kwargs)
    rng = np.random.default_rng(seed)
    obs, _ = envs.reset(seed=seed)
    rows_obs, rows_rew = [obs], []
    for _ in range(steps):
        obs, rew, _, _, _ = envs.step(rng.uniform(-1.0, 1.0, size=(num_envs, 1)).astype(np.float32))
        rows_obs.append(obs)
        rows_rew.append(rew)
    envs.close()
    return {"obs": np.array(rows_obs), "reward": np.array(rows_rew)}


def main() -> None:
    data = {}
    move = TrapezoidalProfile(2.25, 26.25, 1.2, 5.0)
    for name, params, kw in (("nominal", CraneParams(), {}),
                             ("linear_swing", CraneParams(nonlinear=False), {"initial_swing_angle": 0.05})):
        r = simulate(params, move, t_end=36.0, dt=0.02, **kw)
        data[f"simulate_{name}_y"] = r.y[::3]  # every third row keeps the file small
        data[f"simulate_{name}_dy"] = r.dy[::3]
        data[f"simulate_{name}_ddy"] = r.ddy[::3]
        data[f"simulate_{name}_iters"] = r.newton_iterations
    for name, env_id in (("ideal", "LadleCrane-v0"), ("random", "LadleCraneRandom-v0")):
        for key, value in episode(env_id, 300, seed=7).items():
            data[f"env_{name}_{key}"] = value
    for key, value in vector("LadleCraneRandom-v0", 4, 200, seed=11).items():
        data[f"vector_random_{key}"] = value
    np.savez_compressed(OUT, **data)
    print(f"wrote {OUT} ({OUT.stat().st_size / 1024:.0f} KiB, {len(data)} arrays)")


if __name__ == "__main__":
    main()
