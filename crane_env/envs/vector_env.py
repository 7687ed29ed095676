"""``LadleCraneVectorEnv``: B cranes stepped by one call of the batched kernel on (B, ...) arrays.

``gymnasium.make_vec("LadleCrane-v0", num_envs=B, vectorization_mode="vector_entry_point")`` builds it.  There is
no second copy of the physics: a control step of all B cranes is ONE call of
:func:`crane_env.envs.kernel.env_step_serial` (small B) or :func:`crane_env.envs.kernel.env_step_parallel` (threads over
the batch, from ``parallel_threshold`` cranes on), the same compiled code ``LadleCraneEnv`` runs with a batch of
one.  Resets reuse ``LadleCraneEnv.reset`` itself: one internal ``LadleCraneEnv`` (``self.prototype``) validates the
arguments and resets one row at a time with that row's own random generator, and its kernel row is copied into
the batch.  So for the same seeds and actions the vector env reproduces B single environments
(``gymnasium.make_vec(..., vectorization_mode="sync")``) bit for bit: observations, rewards, terminations,
truncations and infos, resets included (``tests/test_vector_env.py`` checks it step by step).

Semantics (as Gymnasium's ``SyncVectorEnv`` over ``gymnasium.make`` envs):

* seeding: ``reset(seed=s)`` seeds sub-env i with ``s + i`` (a list of B seeds or None entries also works); each
  sub-env keeps its own ``np.random.Generator``, drawn in the order of ``LadleCraneEnv.reset`` (rope length,
  payload mass, target, initial swing, each only when randomised), so later autoresets continue that stream.
* autoreset: ``metadata["autoreset_mode"]`` is ``AutoresetMode.NEXT_STEP`` by default (the step after a
  terminated/truncated one resets that sub-env, ignores its action and returns its reset observation and reset
  info with reward 0 and terminated = truncated = False).  ``autoreset_mode=AutoresetMode.SAME_STEP`` resets in the
  same step and returns the last observation and info in ``infos["final_obs"]`` / ``infos["final_info"]``;
  ``DISABLED`` leaves resets to the caller (``reset(options={"reset_mask": mask})``).
* time limits: each sub-env counts its own steps (kernel task row T_STEP); it is truncated by the env itself at
  its ``episode_time_limit`` (``final_error`` paid on that step) and, as ``gymnasium.wrappers.TimeLimit`` does
  around the single env, after ``max_episode_steps`` steps (``make_vec`` passes the registered 900; truncated is
  then set even if the step also terminated, and no ``final_error`` is added, exactly as for
  ``gymnasium.make(..., max_episode_steps=m)`` single envs today).
* infos: a dict of arrays with ``"_key"`` masks, the keys of ``LadleCraneEnv`` infos (float64, int64 for
  ``newton_iterations``, bool for ``delivered``/``is_success``; ``physics_failure`` an object array present only
  when some sub-env failed, masked to those).
* bad input: actions must have shape (B, 1) (or (B,)) and be finite (entries of sub-envs being autoreset this
  step are ignored, as in ``SyncVectorEnv``); otherwise ``ValueError`` naming the offending env indices, raised
  before anything changes.  A physics failure (Newton not converged / non-finite state) in one crane terminates
  that crane's episode only (``infos["physics_failure"][i]``), the others keep running.
* render: ``render_mode="rgb_array"`` renders sub-env 0 only; ``render()`` returns a one-element tuple with its
  frame.  ``"human"`` is not supported for the vector env.

Extras beyond the Gymnasium API: ``reset(options=[...])`` with a list of B dicts gives per-env reset options;
``physical_state(i)``; per-env ``episode_params`` (list of CraneParams), ``episode_targets`` (array).
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .env import LadleCraneEnv
from .kernel import (
    F_STATUS,
    F_TERMINATED,
    F_TRUNCATED,
    FAILURE_NAMES,
    FLAGS_SIZE,
    O_ITERS,
    O_REWARD,
    OBS_SIZE,
    OUT_NAMES,
    OUT_SIZE,
    STATUS_OK,
    T_DELIVERED,
    T_STEP,
    TASK_SIZE,
    env_step_parallel,
    env_step_serial,
    state_size,
    work_array,
)
from ..physics.params import packed_size

__all__ = ["DEFAULT_PARALLEL_THRESHOLD", "INFO_KEYS", "LadleCraneVectorEnv"]

def _prefer_workqueue_threads() -> str:
    """Choose numba's own ``workqueue`` threading layer for the threaded kernel, unless the user picked a layer
    (``NUMBA_THREADING_LAYER``) or numba's threads already run.

    Two reasons, both seen on the 2-core development machine, not to use numba's default pick, the OpenMP layer,
    here: (1) it shares libgomp with torch, and its start-up can undo ``torch.set_num_threads(1)`` (torch then runs
    PPO's small matrix products on 2 OpenMP threads, many times slower when the cores are busy;
    ``tests/test_vector_env.py::test_threaded_kernel_leaves_torch_single_threaded``); (2) its spin-waiting barrier
    degrades much more than workqueue when other processes share the cores.  The workqueue layer must not be
    entered from several Python threads at once (SB3 and Gymnasium do not).  Returns the layer numba will use
    ("default" when undecided)."""
    import numba
    from numba.np.ufunc import parallel

    if not parallel._is_initialized and str(numba.config.THREADING_LAYER).lower() == "default" \
            and "NUMBA_THREADING_LAYER" not in os.environ:
        numba.config.THREADING_LAYER = "workqueue"
    return str(numba.config.THREADING_LAYER)


_prefer_workqueue_threads()

#: Below this many cranes the step always runs ``env_step_serial``; from it on it may run ``env_step_parallel``
#: (numba threads over the batch, workqueue layer).  Measured on the shared 2-core development machine
#: (``benchmarks/bench_vector.py``, section "serial vs parallel kernel"): the thread launch costs more than it
#: saves below about 128-256 cranes; above, the adaptive choice decides.
DEFAULT_PARALLEL_THRESHOLD = 128


class _KernelChooser:
    """Run the threaded kernel or the serial one, whichever is faster *now*.

    Both compute bit-identical results (same row function), so the choice only affects speed.  On a machine shared
    with other busy processes a thread of the parallel region is often descheduled and the whole step waits for
    it (measured: 10-20x slower than serial at load 7 on 2 cores), while on an idle machine it is about 2x faster.
    So the wall time of each call is tracked (exponential average) and the other kernel is probed now and then
    (two calls, the faster one counts), with the probe interval doubling each time the probe loses (16 .. 1024
    calls), which bounds the cost of probing a bad choice to a few per cent."""

    MIN_INTERVAL, MAX_INTERVAL = 16, 1024

    def __init__(self, adaptive: bool):
        self.kernels = (env_step_serial, env_step_parallel)
        self.adaptive = adaptive
        self.current = 1  # start threaded
        self.mean = [None, None]
        self.warm = [False, False]
        self.calls = 0
        self.interval = self.MIN_INTERVAL
        self.next_probe = self.MIN_INTERVAL
        self.probe_left = 0
        self.probe_best = math.inf
        self.clock = time.perf_counter

    @property
    def name(self) -> str:
        return ("serial", "parallel")[self.current]

    def __call__(self, *args) -> None:
        if not self.adaptive:
            self.kernels[1](*args)
            return
        self.calls += 1
        if self.probe_left == 0 and self.calls >= self.next_probe:
            self.probe_left = 2
            self.probe_best = math.inf
        k = 1 - self.current if self.probe_left else self.current
        t0 = self.clock()
        self.kernels[k](*args)
        dt = self.clock() - t0
        if not self.warm[k]:  # the first call may load or compile the kernel: not a timing
            self.warm[k] = True
            return
        if self.probe_left:
            self.probe_best = min(self.probe_best, dt)
            self.probe_left -= 1
            if self.probe_left == 0:
                cur = self.mean[self.current]
                self.mean[k] = self.probe_best
                if cur is None or self.probe_best < 0.9 * cur:
                    self.current = k
                    self.interval = self.MIN_INTERVAL
                else:
                    self.interval = min(2 * self.interval, self.MAX_INTERVAL)
                self.next_probe = self.calls + self.interval
        else:
            m = self.mean[k]
            self.mean[k] = dt if m is None else 0.8 * m + 0.2 * dt


# Info layout: the kernel's output columns as LadleCraneEnv._info names them (minus "reward"), then the rest.
_OUT_INFO = [(name, k) for k, name in enumerate(OUT_NAMES) if name != "reward"]
_EXTRA_KEYS = ("delivered", "is_success", "target", "rope_length", "payload_mass")
INFO_KEYS = tuple(name for name, _ in _OUT_INFO) + _EXTRA_KEYS  # physics_failure only on failure
_INFO_COLS = [k for _, k in _OUT_INFO]
_MASK_KEYS = tuple("_" + k for k in INFO_KEYS)


def _autoreset_mode(value) -> AutoresetMode:
    if isinstance(value, AutoresetMode):
        return value
    try:
        return AutoresetMode(value)
    except ValueError:
        for mode in AutoresetMode:
            if isinstance(value, str) and value.upper() == mode.name:
                return mode
    raise ValueError(f"LadleCraneVectorEnv.autoreset_mode = {value!r} must be one of "
                     f"{[m.value for m in AutoresetMode]} (or an AutoresetMode)")


class LadleCraneVectorEnv(VectorEnv):
    """B independent ``LadleCrane-v0`` cranes stepped together by the compiled batched kernel.

    Args:
        num_envs: B >= 1.
        max_episode_steps: truncate each sub-env after this many steps, as ``TimeLimit`` does for the single env
            (``make_vec`` passes the registered 900); None: only the env's own ``episode_time_limit``.
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` (default), ``SAME_STEP`` or ``DISABLED``.
        parallel_threshold: below this many cranes the serial kernel always runs (default
            ``DEFAULT_PARALLEL_THRESHOLD``); from it on the threaded one, or with ``adaptive_kernel`` whichever of
            the two is faster at the moment.
        adaptive_kernel: True (default): time both kernels while running and use the faster (results are
            bit-identical either way; see ``_KernelChooser``); False: always the threaded kernel from the threshold.
        render_mode: None or ``"rgb_array"`` (sub-env 0).
        **env_kwargs: every keyword argument of :class:`LadleCraneEnv` (validated by it), shared by all sub-envs;
            randomisation ranges are drawn per sub-env at each of its resets.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        parallel_threshold: int | None = None,
        adaptive_kernel: bool = True,
        render_mode: str | None = None,
        **env_kwargs: Any,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"LadleCraneVectorEnv.num_envs = {num_envs!r} must be an integer >= 1")
        if max_episode_steps is not None:
            if isinstance(max_episode_steps, bool) or int(max_episode_steps) != max_episode_steps \
                    or max_episode_steps < 1:
                raise ValueError(f"LadleCraneVectorEnv.max_episode_steps = {max_episode_steps!r} must be an "
                                 "integer >= 1 or None")
            max_episode_steps = int(max_episode_steps)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"LadleCraneVectorEnv.render_mode = {render_mode!r} must be one of "
                             f"{self.metadata['render_modes']} or None (the vector env renders sub-env 0)")
        if parallel_threshold is None:
            parallel_threshold = DEFAULT_PARALLEL_THRESHOLD
        if isinstance(parallel_threshold, bool) or int(parallel_threshold) != parallel_threshold \
                or parallel_threshold < 1:
            raise ValueError(f"LadleCraneVectorEnv.parallel_threshold = {parallel_threshold!r} must be an "
                             "integer >= 1")
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}

        #: The single environment whose (validated) arguments all sub-envs share; it also performs every reset.
        self.prototype = LadleCraneEnv(render_mode=render_mode, **env_kwargs)
        proto = self.prototype
        self.env_kwargs = dict(env_kwargs)
        self.num_envs = int(num_envs)
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.parallel_threshold = int(parallel_threshold)
        self.params = proto.params
        self.control_dt = proto.control_dt
        self.physics_dt = proto.physics_dt
        self.dt = proto.dt
        self.max_acceleration = proto.max_acceleration
        self.max_speed = proto.max_speed
        self.rail_limits = proto.rail_limits
        self.episode_time_limit = proto.episode_time_limit
        self.reward_weights = dict(proto.reward_weights)

        self.single_action_space = proto.action_space
        self.single_observation_space = proto.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)

        b = self.num_envs
        n = proto.params.n_modes
        self._n_modes = n
        self._pk = np.zeros((b, packed_size(n)))
        self._state = np.zeros((b, state_size(n)))
        self._backup = np.zeros_like(self._state)
        self._task = np.zeros((b, TASK_SIZE))
        self._ctrl, self._weights = proto.kernel_settings()
        self._cmd = np.zeros(b)
        self._obs = np.zeros((b, OBS_SIZE), dtype=np.float32)
        self._out = np.zeros((b, OUT_SIZE))
        self._flags = np.zeros((b, FLAGS_SIZE), dtype=np.int64)
        self._work = work_array(b, n)
        self._kernel = _KernelChooser(bool(adaptive_kernel)) if b >= self.parallel_threshold else env_step_serial
        self._target = np.zeros(b)
        self._rope = np.zeros(b)
        self._mass = np.zeros(b)
        self.episode_params = [proto.params] * b
        self._rngs: list[np.random.Generator | None] = [None] * b
        self._autoreset = np.zeros(b, dtype=np.bool_)
        self._needs_reset = True

    @property
    def kernel_in_use(self) -> str:
        """"serial" or "parallel": the compiled step the next call will use."""
        k = self._kernel
        return k.name if isinstance(k, _KernelChooser) else "serial"

    # ---- per-env views ---------------------------------------------------------------------------------------
    @property
    def episode_targets(self) -> np.ndarray:
        return self._target.copy()

    @property
    def sub_env_np_random(self) -> list[np.random.Generator | None]:
        """Each sub-env's own generator (None before its first reset)."""
        return list(self._rngs)

    def physical_state(self, index: int) -> dict[str, Any]:
        """``LadleCraneEnv.physical_state()`` of sub-env ``index``."""
        self._load_row(self._index(index))
        return self.prototype.physical_state()

    def _index(self, index) -> int:
        i = int(index)
        if not 0 <= i < self.num_envs:
            raise IndexError(f"LadleCraneVectorEnv: env index {index!r} out of range [0, {self.num_envs})")
        return i

    def _load_row(self, i: int) -> None:
        """Put row i into the prototype (for physical_state and render)."""
        self.prototype.load_kernel_row(self._pk[i], self._state[i], self.episode_params[i], self._target[i])

    # ---- reset -----------------------------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | list | None = None):
        b = self.num_envs
        if seed is None:
            seeds = [None] * b
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            super().reset(seed=int(seed))
            seeds = [int(seed) + i for i in range(b)]
        else:
            seeds = list(seed)
            if len(seeds) != b:
                raise ValueError(f"LadleCraneVectorEnv.reset: a list of seeds must have num_envs = {b} entries, "
                                 f"got {len(seeds)}")
        mask = None
        if isinstance(options, (list, tuple)):
            if len(options) != b:
                raise ValueError(f"LadleCraneVectorEnv.reset: a list of options must have num_envs = {b} dicts, "
                                 f"got {len(options)}")
            per_env = [dict(o or {}) for o in options]
        else:
            opts = dict(options or {})
            if "reset_mask" in opts:
                mask = np.asarray(opts.pop("reset_mask"))
                if mask.shape != (b,) or mask.dtype != np.bool_ or not mask.any():
                    raise ValueError(f"LadleCraneVectorEnv.reset: options['reset_mask'] must be a bool array of "
                                     f"shape ({b},) with at least one True, got {mask!r}")
            per_env = [opts] * b
        rows = np.arange(b) if mask is None else np.flatnonzero(mask)
        if mask is None:
            self._needs_reset = True
        self._reset_rows(rows, [seeds[i] for i in rows], [per_env[i] for i in rows])
        self._autoreset[rows] = False
        self._needs_reset = False
        return self._obs.copy(), self._infos(mask)

    def _reset_rows(self, rows, seeds, options) -> None:
        """Reset the given rows with LadleCraneEnv.reset (each row's own generator) and copy its kernel row in."""
        proto = self.prototype
        for i, seed, opts in zip(rows, seeds, options):
            if seed is not None:
                proto.reset(seed=int(seed), options=opts or None)
                self._rngs[i] = proto.np_random
            else:
                if self._rngs[i] is None:
                    self._rngs[i] = seeding.np_random()[0]
                proto.np_random = self._rngs[i]
                proto.reset(options=opts or None)
            row = proto.kernel_row()
            self._pk[i] = row["packed_params"]
            self._state[i] = row["state"]
            self._task[i] = row["task"]
            self._out[i] = row["out"]
            self._obs[i] = row["obs"]
            self._work[i] = row["work"]
            self._flags[i] = 0
            ep = proto.episode_params
            self.episode_params[i] = ep
            self._target[i] = proto.episode_target
            self._rope[i] = ep.rope_length
            self._mass[i] = ep.payload_mass

    # ---- step ------------------------------------------------------------------------------------------------
    def _check_actions(self, actions, ignore: np.ndarray | None) -> np.ndarray:
        b = self.num_envs
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"LadleCraneVectorEnv.step: actions must be a numeric array of shape ({b}, 1), got "
                             f"{type(actions).__name__}") from None
        if a.shape == (b, 1):
            a = a[:, 0]
        elif a.shape != (b,):
            raise ValueError(f"LadleCraneVectorEnv.step: actions must have shape ({b}, 1) (or ({b},)) for "
                             f"num_envs = {b}, got shape {a.shape}")
        finite = np.isfinite(a)
        if not finite.all():
            bad = ~finite if ignore is None else (~finite & ~ignore)
            if bad.any():
                idx = np.flatnonzero(bad)
                shown = ", ".join(f"{i}: {a[i]!r}" for i in idx[:10]) + (" ..." if idx.size > 10 else "")
                raise ValueError(f"LadleCraneVectorEnv.step: actions must be finite; env index "
                                 f"{idx.tolist()[:10]} got NaN or infinite values ({shown})")
        return a

    def step(self, actions):
        if self._needs_reset:
            raise RuntimeError("LadleCraneVectorEnv: call reset() before step()")
        mode = self.autoreset_mode
        resetting = self._autoreset if mode == AutoresetMode.NEXT_STEP else None
        any_resetting = resetting is not None and bool(resetting.any())
        if mode == AutoresetMode.DISABLED and self._autoreset.any():
            idx = np.flatnonzero(self._autoreset).tolist()
            raise RuntimeError(f"LadleCraneVectorEnv (autoreset DISABLED): sub-envs {idx} ended; reset them with "
                               "reset(options={'reset_mask': mask}) before stepping")
        a = self._check_actions(actions, resetting if any_resetting else None)
        cmd = self._cmd
        np.minimum(a, 1.0, out=cmd)
        np.maximum(cmd, -1.0, out=cmd)
        cmd *= self.max_acceleration
        if any_resetting:
            cmd[resetting] = 0.0  # stepped and then overwritten by the reset (cheaper than a masked kernel)
        self._kernel(self._pk, self._state, cmd, self._task, self._ctrl, self._weights, self._obs, self._out,
                     self._flags, self._work, self._backup)
        rewards = self._out[:, O_REWARD].copy()
        terminated = self._flags[:, F_TERMINATED].astype(np.bool_)
        truncated = self._flags[:, F_TRUNCATED].astype(np.bool_)
        if self.max_episode_steps is not None:
            truncated |= self._task[:, T_STEP] >= self.max_episode_steps
        infos_extra: dict[str, Any] = {}
        if any_resetting:
            rows = np.flatnonzero(resetting)
            self._reset_rows(rows, [None] * rows.size, [None] * rows.size)
            rewards[rows] = 0.0
            terminated[rows] = False
            truncated[rows] = False
        done = terminated | truncated
        if mode == AutoresetMode.SAME_STEP and done.any():
            rows = np.flatnonzero(done)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in rows:
                final_obs[i] = self._obs[i].copy()
            infos_extra = {"final_obs": final_obs, "_final_obs": done.copy(),
                           "final_info": self._infos(done), "_final_info": done.copy()}
            self._reset_rows(rows, [None] * rows.size, [None] * rows.size)
            self._autoreset[:] = False
        else:
            self._autoreset = done
        infos = self._infos()
        infos.update(infos_extra)
        return self._obs.copy(), rewards, terminated, truncated, infos

    # ---- infos -----------------------------------------------------------------------------------------------
    def _infos(self, mask: np.ndarray | None = None) -> dict[str, Any]:
        """The infos of the current rows as SyncVectorEnv assembles them (masked entries as given, others 0)."""
        b = self.num_envs
        rows = list(self._out.T.copy())  # (OUT_SIZE, B) C-contiguous copy: the info arrays are its row views
        rows[O_ITERS] = rows[O_ITERS].astype(np.int64)
        delivered = self._task[:, T_DELIVERED] > 0.5
        values = [rows[k] for k in _INFO_COLS]
        values += (delivered, delivered.copy(), self._target.copy(), self._rope.copy(), self._mass.copy())
        if mask is None:
            masks = np.ones((len(INFO_KEYS), b), dtype=np.bool_)
        else:
            masks = np.empty((len(INFO_KEYS), b), dtype=np.bool_)
            masks[:] = mask
            off = ~mask
            for arr in values:
                arr[off] = 0
        infos: dict[str, Any] = dict(zip(INFO_KEYS, values))
        infos.update(zip(_MASK_KEYS, list(masks)))
        status = self._flags[:, F_STATUS]
        failed = status != STATUS_OK
        if mask is not None:
            failed &= mask
        if failed.any():
            names = np.full(b, None, dtype=object)
            for i in np.flatnonzero(failed):
                st = int(status[i])
                names[i] = FAILURE_NAMES.get(st, f"status {st}")
            infos["physics_failure"] = names
            infos["_physics_failure"] = failed
        return infos

    # ---- render / close --------------------------------------------------------------------------------------
    def render(self):
        """A one-element tuple with the rgb_array frame of sub-env 0 (None without a render_mode)."""
        if self.render_mode is None:
            gym.logger.warn("LadleCraneVectorEnv.render() called without a render_mode; pass "
                            "render_mode='rgb_array' to gymnasium.make_vec")
            return None
        if self._needs_reset:
            raise RuntimeError("LadleCraneVectorEnv: call reset() before render()")
        self._load_row(0)
        return (self.prototype.render(),)

    def close_extras(self, **kwargs: Any) -> None:
        self.prototype.close()

