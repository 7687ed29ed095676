"""Stable-Baselines3 ``VecEnv`` adapter for the batched :class:`crane_env.envs.vector_env.LadleCraneVectorEnv`.

SB3 cannot take a Gymnasium vector env: its ``VecEnv`` API resets finished envs immediately, returns only the
observation from ``reset()``, a list of per-env info dicts from ``step()``, with the last observation of a finished
episode in ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"] = truncated and not terminated``
(so that PPO bootstraps the value on time-outs).  :class:`BatchedCraneVecEnv` does exactly what SB3's
``DummyVecEnv`` does over single ``LadleCrane-v0`` envs wrapped in ``Monitor`` -- same seeds (``seed + i``), same
observations, rewards, dones, terminal observations and episode statistics (``tests/test_vector_env.py``
compares them) -- but steps all cranes in one kernel call.

* The wrapped vector env runs with ``AutoresetMode.SAME_STEP``: its ``infos["final_obs"]`` becomes
  ``terminal_observation``.
* ``episode_stats=True`` (default) puts Monitor-style ``info["episode"] = {"r", "l", "t"}`` and
  ``info["is_success"]`` on the info of every finished env, so SB3's ``ep_rew_mean`` / ``success_rate`` logging
  works without a wrapper (``env_is_wrapped(Monitor)`` then answers True).  Wrapping in ``VecMonitor`` also works
  (it overwrites ``info["episode"]`` with identical figures, and warns as it does over Monitor-wrapped envs).
* ``full_info=False`` (default) keeps per-step info dicts minimal for speed (B dicts of ~30 keys each step cost
  about as much as the physics): every info has ``TimeLimit.truncated``; finished envs add ``terminal_observation``,
  ``episode``, ``is_success``.  ``full_info=True`` gives every env the single env's complete info (the final info
  for finished envs, as DummyVecEnv), and fills ``reset_infos`` on autoresets.
* Resets by the adapter (``autoreset_mode=AutoresetMode.DISABLED`` in the wrapped vector env, ``make_batched_vec_env(...,
  adapter_resets=True)``): the adapter resets finished envs itself, in the same step, with per-env reset options
  that VecEnv wrappers ask for through :meth:`BatchedCraneVecEnv.add_reset_options` (``VecTargetMix`` of
  :mod:`agents.learning.vec_wrappers`: a share of the episodes to the rail end); otherwise exactly what the
  ``SAME_STEP`` mode gives (the random draws of an episode do not depend on its options:
  :func:`crane_env.envs.resets.draw_episode`).
* ``get_attr``: per-env values of ``episode_params``, ``episode_target``; anything else is read from the shared
  configuration (``LadleCraneEnv`` arguments such as ``max_speed``, ``render_mode``).  ``env_method`` supports
  ``physical_state``, ``render`` and ``get_wrapper_attr``; ``set_attr`` is refused (the sub-envs share one
  configuration).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from crane_env.envs.vector_env import LadleCraneVectorEnv

__all__ = ["BatchedCraneVecEnv", "ResetOptions", "make_batched_vec_env"]

_PER_ENV_ATTRS = ("episode_params", "episode_target")


#: A reset-options provider: ``fn(rows, seeds, options)`` with the int array of the rows being reset, their seeds
#: (a list, None entries when not seeded) and their option dicts (a list, one per row, to update in place).
ResetOptions = Callable[[np.ndarray, list, list], None]


class BatchedCraneVecEnv(VecEnv):
    """SB3 ``VecEnv`` over one :class:`LadleCraneVectorEnv` (which must use ``AutoresetMode.SAME_STEP``, or
    ``DISABLED``: then the adapter resets finished envs itself, with the options of :meth:`add_reset_options`)."""

    def __init__(self, venv: LadleCraneVectorEnv, *, episode_stats: bool = True, full_info: bool = False):
        if not isinstance(venv, LadleCraneVectorEnv):
            raise TypeError(f"BatchedCraneVecEnv needs a LadleCraneVectorEnv, got {type(venv).__name__}")
        if venv.autoreset_mode not in (AutoresetMode.SAME_STEP, AutoresetMode.DISABLED):
            raise ValueError("BatchedCraneVecEnv needs a LadleCraneVectorEnv with autoreset_mode=SAME_STEP (SB3 "
                             "resets finished envs in the same step) or DISABLED (the adapter resets them), got "
                             f"{venv.autoreset_mode}")
        self.venv = venv
        #: True: the adapter resets finished envs (the vector env's autoreset is DISABLED).
        self.adapter_resets = venv.autoreset_mode == AutoresetMode.DISABLED
        self._option_providers: list[ResetOptions] = []
        self.episode_stats = bool(episode_stats)
        self.full_info = bool(full_info)
        self._actions: np.ndarray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self.spec = venv.spec
        n = self.num_envs
        self._episode_returns = np.zeros(n)
        self._episode_lengths = np.zeros(n, dtype=np.int64)
        self.t_start = time.time()

    # ---- reset options -------------------------------------------------------------------------------------
    def add_reset_options(self, provider: ResetOptions) -> None:
        """Ask ``provider(rows, seeds, options)`` for the options of every reset (the first one and each
        autoreset; see :data:`ResetOptions`); providers run in the order added.  Needs adapter resets
        (``make_batched_vec_env(..., adapter_resets=True)``)."""
        if not self.adapter_resets:
            raise ValueError("BatchedCraneVecEnv.add_reset_options: per-episode reset options need the adapter to "
                             "reset finished envs (make_batched_vec_env(..., adapter_resets=True), i.e. a "
                             "LadleCraneVectorEnv with autoreset_mode=DISABLED)")
        self._option_providers.append(provider)

    def _options_for(self, rows: np.ndarray, seeds: list, options: list) -> list:
        options = [dict(o or {}) for o in options]
        for provider in self._option_providers:
            provider(rows, list(seeds), options)
        return options

    # ---- core API ------------------------------------------------------------------------------------------
    def reset(self) -> VecEnvObs:
        seeds = self._seeds
        if all(s is None for s in seeds):
            seed = None
        elif all(s is not None for s in seeds) and all(s == seeds[0] + i for i, s in enumerate(seeds)):
            seed = int(seeds[0])
        else:
            seed = list(seeds)
        opts = self._options
        if self._option_providers:
            opts = self._options_for(np.arange(self.num_envs), seeds, opts)
        options = None if not any(opts) else list(opts)
        obs, infos = self.venv.reset(seed=seed, options=options)
        self.reset_infos = _info_list(infos, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        self._episode_returns[:] = 0.0
        self._episode_lengths[:] = 0
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("BatchedCraneVecEnv.step_wait() called without step_async()")
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        time_limit = truncated & ~terminated
        if self.adapter_resets:
            return self._finish_step(obs, rewards, dones, time_limit, infos)
        if self.full_info:
            tl = {"TimeLimit.truncated": time_limit.tolist()}
            info_list = _info_list(infos, self.num_envs, tl)
            final = infos.get("final_info")
            if final is not None:
                final_list = _info_list(final, self.num_envs, tl)
                for i in np.flatnonzero(dones):
                    self.reset_infos[i] = info_list[i]
                    del self.reset_infos[i]["TimeLimit.truncated"]
                    info_list[i] = final_list[i]
        else:
            info_list = [{"TimeLimit.truncated": False} for _ in range(self.num_envs)]
            for i in np.flatnonzero(time_limit):
                info_list[i]["TimeLimit.truncated"] = True
        self._episode_returns += rewards
        self._episode_lengths += 1
        if dones.any():
            final_obs = infos["final_obs"]
            success = infos["final_info"]["is_success"]
            now = time.time()
            for i in np.flatnonzero(dones):
                info = info_list[i]
                info["terminal_observation"] = final_obs[i]
                if self.episode_stats:
                    info["episode"] = {"r": round(float(self._episode_returns[i]), 6),
                                       "l": int(self._episode_lengths[i]), "t": round(now - self.t_start, 6)}
                    info["is_success"] = bool(success[i])
                self._episode_returns[i] = 0.0
                self._episode_lengths[i] = 0
        return obs, rewards.astype(np.float32), dones, info_list

    def _finish_step(self, obs, rewards, dones, time_limit, infos) -> VecEnvStepReturn:
        """A step with adapter resets: the step's infos are the final ones of the finished envs, which are reset
        here (grouped by their reset options), as the SAME_STEP mode would."""
        n = self.num_envs
        if self.full_info:
            info_list = _info_list(infos, n, {"TimeLimit.truncated": time_limit.tolist()})
        else:
            info_list = [{"TimeLimit.truncated": False} for _ in range(n)]
            for i in np.flatnonzero(time_limit):
                info_list[i]["TimeLimit.truncated"] = True
        self._episode_returns += rewards
        self._episode_lengths += 1
        if dones.any():
            rows = np.flatnonzero(dones)
            final_obs = obs[rows].copy()
            success = np.asarray(infos["is_success"])
            now = time.time()
            for j, i in enumerate(rows):
                info = info_list[i]
                info["terminal_observation"] = final_obs[j]
                if self.episode_stats:
                    info["episode"] = {"r": round(float(self._episode_returns[i]), 6),
                                       "l": int(self._episode_lengths[i]), "t": round(now - self.t_start, 6)}
                    info["is_success"] = bool(success[i])
                self._episode_returns[i] = 0.0
                self._episode_lengths[i] = 0
            options = self._options_for(rows, [None] * rows.size, [{} for _ in rows])
            groups: dict[str, list[int]] = {}
            for i, opts in zip(rows, options):
                groups.setdefault(repr(sorted(opts.items())), []).append(int(i))
            for members in groups.values():
                mask = np.zeros(n, dtype=np.bool_)
                mask[members] = True
                opts = options[list(rows).index(members[0])]
                reset_obs, reset_infos = self.venv.reset(options={**opts, "reset_mask": mask})
                obs[mask] = reset_obs[mask]
                if self.full_info:
                    reset_list = _info_list(reset_infos, n)
                    for i in members:
                        self.reset_infos[i] = reset_list[i]
        return obs, rewards.astype(np.float32), dones, info_list

    def close(self) -> None:
        self.venv.close()

    # ---- attributes and methods ----------------------------------------------------------------------------
    def _attr(self, name: str, i: int) -> Any:
        if name == "episode_params":
            return self.venv.episode_params[i]
        if name == "episode_target":
            return float(self.venv.episode_targets[i])
        if hasattr(self.venv, name):
            return getattr(self.venv, name)
        return getattr(self.venv.config, name)

    def has_attr(self, attr_name: str) -> bool:
        return (attr_name in _PER_ENV_ATTRS or hasattr(self.venv, attr_name)
                or hasattr(self.venv.config, attr_name))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if not self.has_attr(attr_name):
            raise AttributeError(f"LadleCrane sub-envs have no attribute {attr_name!r}")
        return [self._attr(attr_name, i) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise NotImplementedError(
            f"BatchedCraneVecEnv.set_attr({attr_name!r}): the batched sub-envs share one configuration; create a "
            "new env with other env_kwargs instead")

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list:
        idx = list(self._get_indices(indices))
        if method_name == "physical_state":
            return [self.venv.physical_state(i) for i in idx]
        if method_name == "get_wrapper_attr":
            return [self._attr(method_args[0] if method_args else method_kwargs["name"], i) for i in idx]
        if method_name == "render":
            if idx != [0]:
                raise NotImplementedError("BatchedCraneVecEnv renders sub-env 0 only: env_method('render', "
                                          "indices=[0])")
            frames = self.venv.render()
            return [None if frames is None else frames[0]]
        raise NotImplementedError(f"BatchedCraneVecEnv.env_method({method_name!r}) is not supported (supported: "
                                  "physical_state, render, get_wrapper_attr)")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        from stable_baselines3.common.monitor import Monitor

        wrapped = self.episode_stats and issubclass(Monitor, wrapper_class)
        return [wrapped for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            return [None for _ in range(self.num_envs)]
        frames = self.venv.render()
        return [frames[0]] + [None] * (self.num_envs - 1)

    def render(self, mode: str | None = None) -> np.ndarray | None:
        frames = self.venv.render() if self.render_mode == "rgb_array" else None
        return None if frames is None else frames[0]


def _info_list(infos: dict[str, Any], n: int, extra: dict[str, list] | None = None) -> list[dict[str, Any]]:
    """Gymnasium's dict-of-arrays infos (with "_key" masks) as SB3's list of per-env dicts (plus ``extra``
    columns of n values each)."""
    full_keys, full_cols, partial = [], [], []
    for key, value in infos.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        mask = infos.get("_" + key)
        col = value.tolist() if isinstance(value, np.ndarray) and value.dtype != object else list(value)
        if mask is None or mask.all():
            full_keys.append(key)
            full_cols.append(col)
        else:
            partial.append((key, col, mask))
    for key, col in (extra or {}).items():
        full_keys.append(key)
        full_cols.append(col)
    out = [dict(zip(full_keys, row)) for row in zip(*full_cols)] if full_keys else [{} for _ in range(n)]
    for key, col, mask in partial:
        for i in np.flatnonzero(mask):
            out[i][key] = col[i]
    return out


def make_batched_vec_env(n_envs: int, seed: int | None = None, env_id: str = "LadleCrane-v0",
                         env_kwargs: dict | None = None, *, full_info: bool = False,
                         adapter_resets: bool = False) -> BatchedCraneVecEnv:
    """An SB3 VecEnv of ``n_envs`` cranes stepped together (``train.py --vec batched``).

    ``env_id`` must be registered with ``vector_entry_point="crane_env.envs.vector_env:LadleCraneVectorEnv"``
    (LadleCrane-v0, LadleCraneRandom-v0); ``env_kwargs`` are LadleCraneEnv arguments (and may include the vector
    env's own ``parallel_threshold`` / ``adaptive_kernel`` / ``max_episode_steps``).  With ``seed``, sub-env i is
    reset with ``seed + i`` at the first reset (as SB3's ``make_vec_env``) and the action space is seeded.
    ``full_info=True`` gives each env the single env's complete info dict every step (slower; see the module
    docstring).  ``adapter_resets=True``: the adapter resets finished envs itself (the vector env's autoreset
    DISABLED), so that VecEnv wrappers can set per-episode reset options (:meth:`BatchedCraneVecEnv.add_reset_options`);
    the same episodes otherwise."""
    import crane_env  # noqa: F401  (registers the ids)

    mode = AutoresetMode.DISABLED if adapter_resets else AutoresetMode.SAME_STEP
    venv = gym.make_vec(env_id, num_envs=int(n_envs), vectorization_mode="vector_entry_point",
                        autoreset_mode=mode, **dict(env_kwargs or {}))
    env = BatchedCraneVecEnv(venv, full_info=full_info)
    if seed is not None:
        env.seed(seed)
        env.action_space.seed(seed)
    return env
