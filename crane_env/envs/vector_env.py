"""``LadleCraneVectorEnv``: B cranes stepped by one call of the batched kernel on (B, ...) arrays.

``gymnasium.make_vec("LadleCrane-v0", num_envs=B, vectorization_mode="vector_entry_point")`` builds it.  There is
no second copy of the physics: a control step of all B cranes is ONE call of
:func:`crane_env.envs.kernel.env_step_serial` (small B) or :func:`crane_env.envs.kernel.env_step_parallel` (threads over
the batch, from ``parallel_threshold`` cranes on), the same compiled code ``LadleCraneEnv`` runs with a batch of
one.  The arguments are validated by the same :class:`~crane_env.envs.config.EnvConfig`, and each row is reset by
the same plain functions as the single env (:func:`crane_env.envs.resets.draw_episode` with that row's own random
generator, then :func:`~crane_env.envs.resets.reset_row`).  So for the same seeds and actions the vector env
reproduces B single environments
(``gymnasium.make_vec(..., vectorization_mode="sync")``) bit for bit: observations, rewards, terminations,
truncations and infos, resets included (``tests/test_vector_env.py`` checks it step by step).

Semantics (as Gymnasium's ``SyncVectorEnv`` over ``gymnasium.make`` envs):

* seeding: ``reset(seed=s)`` seeds sub-env i with ``s + i`` (a list of B seeds or None entries also works); each
  sub-env keeps its own ``np.random.Generator``, drawn in the order of ``draw_episode`` (rope length, payload
  mass, target, initial swing, each only when randomised), so later autoresets continue that stream.
* autoreset: ``metadata["autoreset_mode"]`` is ``AutoresetMode.NEXT_STEP`` by default (the step after a
  terminated/truncated one resets that sub-env, ignores its action and returns its reset observation and reset
  info with reward 0 and terminated = truncated = False).  ``autoreset_mode=AutoresetMode.SAME_STEP`` resets in the
  same step and returns the last observation and info in ``infos["final_obs"]`` / ``infos["final_info"]``;
  ``DISABLED`` leaves resets to the caller (``reset(options={"reset_mask": mask})``).
* time limits: each sub-env counts its own steps (kernel episode row); it is truncated by the env itself at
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
``physical_state(i)``; per-env ``episode_params`` (list of CraneParams), ``episode_targets`` (array); ``config``
(the shared :class:`~crane_env.envs.config.EnvConfig`, whose fields are the single env's attributes).

Threads: the threaded kernel runs on numba's ``workqueue`` threading layer by default (argument
``threading_layer``; see :func:`select_threading_layer`).  The layer is chosen when a vector env first needs the
threaded kernel (``num_envs >= parallel_threshold``), never on import.
"""

from __future__ import annotations

import collections
import math
import os
import time
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..physics import checks
from ..physics.lanes import MAX_MODES
from .batch import CraneBatch
from .config import EnvConfig
from .kernel import O_ITERS, O_REWARD, OUT_NAMES, TRACE_NAMES, env_step_parallel, env_step_serial
from .resets import draw_episode, reset_row
from .spec import action_space, observation_space

__all__ = ["DEFAULT_PARALLEL_THRESHOLD", "INFO_KEYS", "LadleCraneVectorEnv", "select_threading_layer"]


def select_threading_layer(layer: str | None = "workqueue") -> str:
    """Ask numba to run its threaded code on ``layer`` (None: leave numba's own choice), unless the user already
    chose one (``NUMBA_THREADING_LAYER`` or ``numba.config.THREADING_LAYER``) or numba's threads already run.
    Returns the layer numba will use ("default" while undecided).

    ``LadleCraneVectorEnv`` calls it when it first needs its threaded kernel, with its ``threading_layer``
    argument (default ``"workqueue"``).  Two reasons, both seen on the 2-core development machine, not to use
    numba's default pick, the OpenMP layer, there: (1) it shares libgomp with torch, and its start-up can undo
    ``torch.set_num_threads(1)`` (torch then runs PPO's small matrix products on 2 OpenMP threads, many times slower
    when the cores are busy; ``tests/test_vector_env.py::test_threaded_kernel_leaves_torch_single_threaded``);
    (2) its spin-waiting barrier degrades much more than workqueue when other processes share the cores.  The
    workqueue layer must not be entered from several Python threads at once (SB3 and Gymnasium do not)."""
    import numba
    from numba.np.ufunc import parallel

    if layer is not None and not parallel._is_initialized \
            and str(numba.config.THREADING_LAYER).lower() == "default" and "NUMBA_THREADING_LAYER" not in os.environ:
        numba.config.THREADING_LAYER = layer
    return str(numba.config.THREADING_LAYER)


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
    So the wall time of each call is tracked and the other kernel is probed now and then (``PROBE_CALLS`` calls,
    the fastest one counts: measured at B = 1024, the threaded kernel's first two calls after a stretch of serial
    ones take up to twice its usual time, while the second core wakes up); the probe wins if it beats 0.9x the
    fastest of the kernel in use's last ``RECENT`` calls (a minimum, like the probe's: on this machine the
    threaded kernel alternates between stretches at its own speed and stretches at the serial one's, and an
    average would compare the probe's best with a mixture).  The probe interval doubles each time the probe loses
    (16 .. 1024 calls), which bounds the cost of probing a bad choice to a few per cent; and the other kernel is
    probed at once when the one in use runs (exponential average) 1.5x slower than the other's last probe."""

    MIN_INTERVAL, MAX_INTERVAL = 16, 1024
    PROBE_CALLS = 4
    RECENT = 8

    def __init__(self, adaptive: bool):
        self.kernels = (env_step_serial, env_step_parallel)
        self.adaptive = adaptive
        self.current = 1  # start threaded
        self.mean = [None, None]
        self.recent = (collections.deque(maxlen=self.RECENT), collections.deque(maxlen=self.RECENT))
        self.last_probe = [None, None]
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
            self.probe_left = self.PROBE_CALLS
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
                recent = self.recent[self.current]
                cur = min(recent) if recent else None
                self.last_probe[k] = self.probe_best
                if cur is None or self.probe_best < 0.9 * cur:
                    self.current = k
                    self.interval = self.MIN_INTERVAL
                    self.mean[k] = self.probe_best
                    self.recent[k].clear()
                    self.recent[k].append(self.probe_best)
                else:
                    self.interval = min(2 * self.interval, self.MAX_INTERVAL)
                self.next_probe = self.calls + self.interval
        else:
            self.recent[k].append(dt)
            m = self.mean[k]
            self.mean[k] = m = dt if m is None else 0.8 * m + 0.2 * dt
            other = self.last_probe[1 - k]
            if other is not None and m > 1.5 * other and self.next_probe > self.calls + 1:
                # the kernel in use got much slower than the other was: probe it again now, against its latest
                self.recent[k].clear()
                self.recent[k].append(dt)
                self.interval = self.MIN_INTERVAL
                self.next_probe = self.calls + 1


# Info layout: the kernel's output columns as LadleCraneEnv infos name them (minus "reward"), then the rest.
_OUT_INFO = [(name, k) for k, name in enumerate(OUT_NAMES) if name != "reward"]
_EXTRA_KEYS = ("delivered", "is_success", "target", "payload_mass")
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
        threading_layer: numba threading layer for the threaded kernel, chosen when this env is built with
            ``num_envs >= parallel_threshold`` (default ``"workqueue"``; None: numba's own choice; an earlier
            choice, by the user or by numba's threads already running, is kept; see :func:`select_threading_layer`).
        render_mode: None or ``"rgb_array"`` (sub-env 0).
        **env_kwargs: every keyword argument of :class:`~crane_env.envs.env.LadleCraneEnv` (validated as there,
            by :class:`~crane_env.envs.config.EnvConfig`), shared by all sub-envs; randomisation ranges are drawn
            per sub-env at each of its resets.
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
        threading_layer: str | None = "workqueue",
        render_mode: str | None = None,
        **env_kwargs: Any,
    ):
        owner = "LadleCraneVectorEnv"
        self.num_envs = checks.integer(owner, "num_envs", num_envs, low=1)
        if max_episode_steps is not None:
            max_episode_steps = checks.integer(owner, "max_episode_steps", max_episode_steps, low=1)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"LadleCraneVectorEnv.render_mode = {render_mode!r} must be one of "
                             f"{self.metadata['render_modes']} or None (the vector env renders sub-env 0)")
        if parallel_threshold is None:
            parallel_threshold = DEFAULT_PARALLEL_THRESHOLD
        self.parallel_threshold = checks.integer(owner, "parallel_threshold", parallel_threshold, low=1)
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}

        #: The validated arguments all sub-envs share (the single env's attributes).
        self.config = EnvConfig(**env_kwargs)
        self.env_kwargs = dict(env_kwargs)
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        config = self.config
        self.params = config.params
        self.control_dt = config.control_dt
        self.physics_dt = config.physics_dt
        self.dt = config.control_dt
        self.max_acceleration = config.max_acceleration
        self.max_speed = config.max_speed
        self.rail_limits = config.rail_limits
        self.episode_time_limit = config.episode_time_limit
        self.reward_weights = config.reward_weights

        self.single_action_space = action_space(config.action_size)
        self.single_observation_space = observation_space(len(config.observed))
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)

        b = self.num_envs
        if config.params.n_modes > MAX_MODES:
            raise ValueError(f"LadleCraneVectorEnv: params.n_modes must be in [1, {MAX_MODES}] (the chunked kernel "
                             f"reserves {MAX_MODES} rows per modal array), got {config.params.n_modes}; the single "
                             "env LadleCrane-v0 takes any number of modes")
        self._batch = CraneBatch(config, b)
        if b >= self.parallel_threshold:
            select_threading_layer(threading_layer)
            self._kernel = _KernelChooser(bool(adaptive_kernel))
        else:
            self._kernel = env_step_serial
        self._target = np.zeros(b)
        self._mass = np.zeros(b)
        self.episode_params = [config.params] * b
        self._rngs: list[np.random.Generator | None] = [None] * b
        self._autoreset = np.zeros(b, dtype=np.bool_)
        self._needs_reset = True
        self._renderer = None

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

    def substep_trace(self) -> dict[str, np.ndarray]:
        """With ``record_substeps=True``: every sub-env's outputs at the end of every physics substep of the last
        step, {name: array (num_envs, n_substeps)} (as ``LadleCraneEnv.substep_trace``; a sub-env autoreset on
        this step shows the step it did before the reset)."""
        if not self.config.record_substeps:
            raise RuntimeError("LadleCraneVectorEnv: substep_trace() needs record_substeps=True")
        trace = self._batch.trace
        return {name: trace[:, :, k].copy() for k, name in enumerate(TRACE_NAMES)}

    def physical_state(self, index: int) -> dict[str, Any]:
        """``LadleCraneEnv.physical_state()`` of sub-env ``index``."""
        return self._batch.physical_state(self._index(index))

    def _index(self, index) -> int:
        i = int(index)
        if not 0 <= i < self.num_envs:
            raise IndexError(f"LadleCraneVectorEnv: env index {index!r} out of range [0, {self.num_envs})")
        return i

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
        return self._batch.obs.copy(), self._infos(mask)

    def _reset_rows(self, rows, seeds, options) -> None:
        """Reset the given rows as LadleCraneEnv.reset does, each with its own generator (seeded: a new one)."""
        for i, seed, opts in zip(rows, seeds, options):
            if seed is not None:
                self._rngs[i] = seeding.np_random(int(seed))[0]
            elif self._rngs[i] is None:
                self._rngs[i] = seeding.np_random()[0]
            episode = draw_episode(self.config, self._rngs[i], opts)
            reset_row(self._batch, i, episode)
            self.episode_params[i] = episode.params
            self._target[i] = episode.target
            self._mass[i] = episode.params.payload_mass

    # ---- step ------------------------------------------------------------------------------------------------
    def _check_actions(self, actions, ignore: np.ndarray | None) -> np.ndarray:
        b = self.num_envs
        size = self.config.action_size
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"LadleCraneVectorEnv.step: actions must be a numeric array of shape ({b}, {size}), "
                             f"got {type(actions).__name__}") from None
        if size == 1 and a.shape == (b,):
            a = a[:, None]
        elif a.shape != (b, size):
            also = f" (or ({b},))" if size == 1 else ""
            raise ValueError(f"LadleCraneVectorEnv.step: actions must have shape ({b}, {size}){also} for "
                             f"num_envs = {b}, got shape {a.shape}")
        finite = np.isfinite(a).all(axis=1)
        if not finite.all():
            bad = ~finite if ignore is None else (~finite & ~ignore)
            if bad.any():
                idx = np.flatnonzero(bad)
                shown = ", ".join(f"{i}: {a[i].tolist()!r}" for i in idx[:10]) + (" ..." if idx.size > 10 else "")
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
        batch = self._batch
        cmd = batch.cmd[:, :a.shape[1]]
        np.minimum(a, 1.0, out=cmd)
        np.maximum(cmd, -1.0, out=cmd)
        cmd[:, 0] *= self.max_acceleration
        if a.shape[1] == 2:
            cmd[:, 1] *= self.config.hoist_max_acceleration
        if any_resetting:
            cmd[resetting] = 0.0  # stepped and then overwritten by the reset (cheaper than a masked kernel)
        batch.step(self._kernel)
        rewards = batch.out[:, O_REWARD].copy()
        terminated = batch.terminated
        truncated = batch.truncated
        if self.max_episode_steps is not None:
            truncated |= batch.steps >= self.max_episode_steps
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
                final_obs[i] = batch.obs[i].copy()
            infos_extra = {"final_obs": final_obs, "_final_obs": done.copy(),
                           "final_info": self._infos(done), "_final_info": done.copy()}
            self._reset_rows(rows, [None] * rows.size, [None] * rows.size)
            self._autoreset[:] = False
        else:
            self._autoreset = done
        infos = self._infos()
        infos.update(infos_extra)
        return batch.obs.copy(), rewards, terminated, truncated, infos

    # ---- infos -----------------------------------------------------------------------------------------------
    def _infos(self, mask: np.ndarray | None = None) -> dict[str, Any]:
        """The infos of the current rows as SyncVectorEnv assembles them (masked entries as given, others 0)."""
        b = self.num_envs
        batch = self._batch
        rows = list(batch.out.T.copy())  # (OUT_SIZE, B) C-contiguous copy: the info arrays are its row views
        rows[O_ITERS] = rows[O_ITERS].astype(np.int64)
        delivered = batch.delivered
        values = [rows[k] for k in _INFO_COLS]
        values += (delivered, delivered.copy(), self._target.copy(), self._mass.copy())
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
        failed = batch.failed
        if mask is not None:
            failed &= mask
        if failed.any():
            names = np.full(b, None, dtype=object)
            for i in np.flatnonzero(failed):
                names[i] = batch.failure(i)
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
        from .render import CraneRenderer

        if self._renderer is None:
            self._renderer = CraneRenderer(self.render_mode, fps=self.metadata["render_fps"])
        return (self._renderer.draw(self.episode_params[0], self.physical_state(0), self.rail_limits,
                                    float(self._target[0])),)

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
