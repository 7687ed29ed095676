"""The Gymnasium environment ``LadleCrane-v0``."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .kernel import (
    C_BETA,
    C_DT,
    C_GAMMA,
    C_MAXITER,
    C_NSUB,
    C_TOL,
    CTRL_SIZE,
    F_STATUS,
    FAILURE_NAMES,
    FLAGS_SIZE,
    OBS_BOUND,
    OBS_SIZE,
    OUT_NAMES,
    OUT_SIZE,
    STATUS_OK,
    T_AMAX,
    T_DELIVERED,
    T_DISTANCE,
    T_MAX_STEPS,
    T_POS_TOL,
    T_RAIL_HI,
    T_RAIL_LO,
    T_TARGET,
    T_TERMINATE_ON_DELIVERY,
    T_VEL_TOL,
    T_VMAX,
    TASK_SIZE,
    env_reset_one,
    env_step_serial,
    state_size,
    work_array,
)
from ..physics.params import CraneParams
from .rewards import DEFAULT_WEIGHTS, WEIGHT_NAMES

__all__ = ["LadleCraneEnv"]

_RANDOM_KEYS = ("rope_length", "payload_mass", "target", "initial_swing_angle")


def _pair(name: str, value, low: float, high: float, unit: str):
    if value is None:
        return None
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"LadleCraneEnv.{name} must be a (low, high) pair or None, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and low <= lo <= hi <= high):
        raise ValueError(f"LadleCraneEnv.{name} = {value!r} must satisfy {low:g} <= low <= high <= {high:g} {unit}")
    return lo, hi


def _positive(name: str, value: float, unit: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"LadleCraneEnv.{name} = {value!r} must be a finite number > 0 {unit}")
    return value


class LadleCraneEnv(gym.Env):
    """Carry a ladle across a flexible crane girder and stop it there, still, quickly.

    ## Description
    The coupled model of the paper (``docs/model.md``): a simply supported Euler-Bernoulli main beam (N sine
    modes, modal damping), a trolley on it, a payload swinging on a rigid massless rope, and a cabin hung from
    the beam by a spring and damper, integrated by Newmark's average-acceleration method with a Newton solve of
    the coupled nonlinear equations at every physics substep.  The agent commands the trolley's acceleration.
    With default arguments every episode is the paper's nominal move: Table 1 parameters, from 2.25 m to
    26.25 m, payload at rest, beam and cabin in static equilibrium.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: the trolley acceleration command as a fraction of ``max_acceleration``
    (a_max, default 0.5 m/s^2).  Actions outside [-1, 1] are clipped; NaN or infinite actions raise ValueError.
    The command is held over the control period ``dt`` (zero-order hold).

    Limits: the trolley speed never exceeds ``max_speed`` (v_max, default 1.2 m/s): the acceleration is cut to
    zero there.  The trolley never leaves the rails ``rail_limits`` (default (2.25, 26.25) m, the paper's x_s
    and l_b - x_e): once its stopping distance at a_max reaches a rail end, an end-limit brake overrides the
    command and decelerates it (at up to a_max) to stop at the rail end; at standstill on a
    rail end, commands towards it are ignored.  ``info["trolley_acceleration"]`` is the acceleration applied.

    ## Observation Space
    ``Box(-100, 100, (9,), float32)``, every entry scaled to order one (and clipped to +-100):

    | idx | observation          | definition                               | unit  | scale   |
    |-----|----------------------|------------------------------------------|-------|---------|
    | 0   | target_error         | target - trolley position                | m     | / 10    |
    | 1   | trolley_position     | (x_c - l_b/2) / (l_b/2)                  | -     | -       |
    | 2   | trolley_velocity     | v_c / v_max                              | -     | -       |
    | 3   | swing_angle          | theta (+: payload ahead of trolley)      | rad   | / 0.1   |
    | 4   | swing_rate           | d theta / dt                             | rad/s | / 0.1   |
    | 5   | midspan_deflection   | w(l_b/2), down, from the unloaded beam   | m     | / 0.05  |
    | 6   | midspan_velocity     | d w(l_b/2) / dt                          | m/s   | / 0.05  |
    | 7   | cabin_acceleration   | vertical cabin acceleration, down        | m/s^2 | / 1     |
    | 8   | rope_length          | l_p (varies under randomisation)         | m     | / 10    |

    ## Rewards
    A sum of named terms (see :mod:`crane_env.envs.rewards`), each reported in ``info`` as ``reward_<name>``:
    ``progress`` toward the target, ``time``, ``swing`` (integral of theta^2), ``deflection`` (integral of the
    dynamic midspan deflection squared), ``cabin`` (integral of the cabin acceleration squared),
    ``final_error`` (payload distance from the target on the last step), ``delivery`` (bonus on delivery) and
    ``failure``.  Their weights are constructor arguments.

    ## Starting State
    Trolley at rest at ``start``; beam deflected statically under the loads there, cabin spring stretched by
    m_d g / k_d, payload hanging at rest at ``initial_swing_angle``.

    ## Episode End
    * terminated: the payload is delivered and settled: |x_c - target| <= ``position_tolerance`` (0.02 m),
      |v_c| <= ``velocity_tolerance`` (0.02 m/s), the payload's horizontal offset from the trolley
      |l_p sin theta| <= 0.02 m and its horizontal speed relative to it |l_p theta' cos theta| <= 0.02 m/s.
      With ``terminate_on_delivery=False`` the episode runs on to its time limit (for residual-swing studies).
    * terminated on a physics failure (a Newton iteration that does not converge or a non-finite state):
      ``info["physics_failure"]`` says which, the state stays at the last good one, never NaN.
    * truncated: the time limit ``episode_time_limit`` (90 s = 900 steps, also registered as
      ``max_episode_steps``).  Change the episode length with ``episode_time_limit`` and pass the matching
      ``max_episode_steps`` to ``gymnasium.make`` (e.g. ``episode_time_limit=120, max_episode_steps=1200``):
      ``final_error`` is paid on the environment's own last step, which the wrapper cannot tell it about.

    ## Arguments
    | argument                                   | default          | meaning                               |
    |--------------------------------------------|------------------|---------------------------------------|
    | params                                     | CraneParams()    | the crane (Table 1)                   |
    | start, target                              | 2.25, 26.25 m    | start and target trolley positions    |
    | rail_limits                                | (2.25, 26.25) m  | trolley travel limits                 |
    | max_acceleration, max_speed                | 0.5 m/s^2, 1.2   | a_max, v_max                          |
    | control_dt, physics_dt                     | 0.1 s, 0.02 s    | control period, Newmark step          |
    | episode_time_limit                         | 90 s             | truncation                            |
    | terminate_on_delivery                      | True             |                                       |
    | position_tolerance, velocity_tolerance     | 0.02 m, 0.02 m/s | delivery test                         |
    | initial_swing_angle                        | 0 rad            |                                       |
    | rope_length_range, payload_mass_range,     | None             | (low, high) ranges of uniform         |
    | target_range, initial_swing_range          |                  | randomisation at each reset           |
    | progress_weight ... failure_penalty        | see rewards.py   | reward weights                        |
    | newton_tol, newton_max_iter                | 1e-10, 25        | Newton convergence per substep        |
    | render_mode                                | None             | "human" or "rgb_array"                |

    ``reset(options=...)`` accepts ``rope_length``, ``payload_mass``, ``target``, ``start`` and
    ``initial_swing_angle`` to fix those values for one episode (overriding randomisation).

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(
        self,
        *,
        params: CraneParams | None = None,
        start: float = 2.25,
        target: float = 26.25,
        rail_limits: tuple[float, float] = (2.25, 26.25),
        max_acceleration: float = 0.5,
        max_speed: float = 1.2,
        control_dt: float = 0.1,
        physics_dt: float = 0.02,
        episode_time_limit: float = 90.0,
        terminate_on_delivery: bool = True,
        position_tolerance: float = 0.02,
        velocity_tolerance: float = 0.02,
        initial_swing_angle: float = 0.0,
        rope_length_range: tuple[float, float] | None = None,
        payload_mass_range: tuple[float, float] | None = None,
        target_range: tuple[float, float] | None = None,
        initial_swing_range: tuple[float, float] | None = None,
        progress_weight: float = DEFAULT_WEIGHTS["progress_weight"],
        time_weight: float = DEFAULT_WEIGHTS["time_weight"],
        swing_weight: float = DEFAULT_WEIGHTS["swing_weight"],
        deflection_weight: float = DEFAULT_WEIGHTS["deflection_weight"],
        cabin_weight: float = DEFAULT_WEIGHTS["cabin_weight"],
        final_error_weight: float = DEFAULT_WEIGHTS["final_error_weight"],
        delivery_bonus: float = DEFAULT_WEIGHTS["delivery_bonus"],
        failure_penalty: float = DEFAULT_WEIGHTS["failure_penalty"],
        newton_tol: float = 1e-10,
        newton_max_iter: int = 25,
        render_mode: str | None = None,
    ):
        self.params = CraneParams() if params is None else params
        if not isinstance(self.params, CraneParams):
            raise ValueError(f"LadleCraneEnv.params must be a CraneParams, got {type(self.params).__name__}")
        lb = self.params.beam_length
        self.rail_limits = _pair("rail_limits", rail_limits, 0.0, lb, "m (within the beam)")
        lo, hi = self.rail_limits
        if not hi > lo:
            raise ValueError(f"LadleCraneEnv.rail_limits = {rail_limits!r} must have low < high")
        self.start = self._on_rails("start", start)
        self.target = self._on_rails("target", target)
        self.max_acceleration = _positive("max_acceleration", max_acceleration, "m/s^2")
        self.max_speed = _positive("max_speed", max_speed, "m/s")
        self.control_dt = _positive("control_dt", control_dt, "s")
        self.physics_dt = _positive("physics_dt", physics_dt, "s")
        ratio = self.control_dt / self.physics_dt
        self.n_substeps = int(round(ratio))
        if self.n_substeps < 1 or abs(ratio - self.n_substeps) > 1e-9 * max(1.0, ratio):
            raise ValueError(
                f"LadleCraneEnv.control_dt = {control_dt!r} s must be a whole multiple (>= 1) of physics_dt = "
                f"{physics_dt!r} s"
            )
        self.episode_time_limit = _positive("episode_time_limit", episode_time_limit, "s")
        self.max_episode_steps = int(math.ceil(self.episode_time_limit / self.control_dt - 1e-9))
        self.terminate_on_delivery = bool(terminate_on_delivery)
        self.position_tolerance = _positive("position_tolerance", position_tolerance, "m")
        self.velocity_tolerance = _positive("velocity_tolerance", velocity_tolerance, "m/s")
        self.initial_swing_angle = self._swing("initial_swing_angle", initial_swing_angle)
        self.rope_length_range = _pair("rope_length_range", rope_length_range, 1e-6, math.inf, "m")
        self.payload_mass_range = _pair("payload_mass_range", payload_mass_range, 0.0, math.inf, "kg")
        self.target_range = _pair("target_range", target_range, lo, hi, "m (within rail_limits)")
        self.initial_swing_range = _pair("initial_swing_range", initial_swing_range, -1.5, 1.5, "rad")
        weights = dict(progress_weight=progress_weight, time_weight=time_weight, swing_weight=swing_weight,
                       deflection_weight=deflection_weight, cabin_weight=cabin_weight,
                       final_error_weight=final_error_weight, delivery_bonus=delivery_bonus,
                       failure_penalty=failure_penalty)
        for name, value in weights.items():
            if not math.isfinite(float(value)):
                raise ValueError(f"LadleCraneEnv.{name} = {value!r} must be finite")
        self.reward_weights = {k: float(weights[k]) for k in WEIGHT_NAMES}
        self._weights = np.array([self.reward_weights[k] for k in WEIGHT_NAMES])
        self.newton_tol = _positive("newton_tol", newton_tol, "")
        if isinstance(newton_max_iter, bool) or not float(newton_max_iter).is_integer() or newton_max_iter < 1:
            raise ValueError(f"LadleCraneEnv.newton_max_iter = {newton_max_iter!r} must be an integer >= 1")
        self.newton_max_iter = int(newton_max_iter)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"LadleCraneEnv.render_mode = {render_mode!r} must be one of "
                             f"{self.metadata['render_modes']} or None")
        self.render_mode = render_mode
        self.dt = self.control_dt

        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(OBS_SIZE,), dtype=np.float32)

        n = self.params.n_modes
        self._n_modes = n
        self._state = np.zeros((1, state_size(n)))
        self._backup = np.zeros_like(self._state)
        self._task = np.zeros((1, TASK_SIZE))
        self._ctrl = np.zeros(CTRL_SIZE)
        self._ctrl[C_NSUB] = self.n_substeps
        self._ctrl[C_DT] = self.physics_dt
        self._ctrl[C_BETA] = 0.25
        self._ctrl[C_GAMMA] = 0.5
        self._ctrl[C_TOL] = self.newton_tol
        self._ctrl[C_MAXITER] = self.newton_max_iter
        self._cmd = np.zeros(1)
        self._obs = np.zeros((1, OBS_SIZE), dtype=np.float32)
        self._out = np.zeros((1, OUT_SIZE))
        self._flags = np.zeros((1, FLAGS_SIZE), dtype=np.int64)
        self._work = work_array(1, n)
        self._pk = self.params.packed()[None, :]
        self.episode_params = self.params
        self.episode_target = self.target
        self._renderer = None
        self._needs_reset = True

    # ------------------------------------------------------------------------------------------------------
    def _on_rails(self, name: str, value: float) -> float:
        value = float(value)
        lo, hi = self.rail_limits
        if not (math.isfinite(value) and lo <= value <= hi):
            raise ValueError(f"LadleCraneEnv.{name} = {value!r} must be within the rails [{lo:g}, {hi:g}] m")
        return value

    @staticmethod
    def _swing(name: str, value: float) -> float:
        value = float(value)
        if not (math.isfinite(value) and abs(value) < 1.5):
            raise ValueError(f"LadleCraneEnv.{name} = {value!r} must be in (-1.5, 1.5) rad")
        return value

    def _draw(self, rng_range):
        lo, hi = rng_range
        return float(self.np_random.uniform(lo, hi))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"rope_length", "payload_mass", "target", "start", "initial_swing_angle"}
        if unknown:
            raise ValueError(f"LadleCraneEnv.reset: unknown options {sorted(unknown)}; allowed: rope_length, "
                             "payload_mass, target, start, initial_swing_angle")
        # Draws in a fixed order, each only when its randomisation is on, so a seed fixes the episode.
        rope = self._draw(self.rope_length_range) if self.rope_length_range else self.params.rope_length
        mass = self._draw(self.payload_mass_range) if self.payload_mass_range else self.params.payload_mass
        target = self._draw(self.target_range) if self.target_range else self.target
        swing = self._draw(self.initial_swing_range) if self.initial_swing_range else self.initial_swing_angle
        rope = float(options.get("rope_length", rope))
        mass = float(options.get("payload_mass", mass))
        target = self._on_rails("target", options.get("target", target))
        start = self._on_rails("start", options.get("start", self.start))
        swing = self._swing("initial_swing_angle", options.get("initial_swing_angle", swing))
        if rope != self.params.rope_length or mass != self.params.payload_mass:
            self.episode_params = self.params.replace(rope_length=rope, payload_mass=mass)
        else:
            self.episode_params = self.params
        self._pk = self.episode_params.packed()[None, :]
        self.episode_target = target
        tk = self._task[0]
        tk[T_TARGET] = target
        tk[T_DISTANCE] = max(abs(target - start), 1.0)
        tk[T_AMAX] = self.max_acceleration
        tk[T_VMAX] = self.max_speed
        tk[T_RAIL_LO], tk[T_RAIL_HI] = self.rail_limits
        tk[T_MAX_STEPS] = self.max_episode_steps
        tk[T_TERMINATE_ON_DELIVERY] = 1.0 if self.terminate_on_delivery else 0.0
        tk[T_POS_TOL] = self.position_tolerance
        tk[T_VEL_TOL] = self.velocity_tolerance
        env_reset_one(0, self._pk, self._state, self._task, self._out, self._obs, start, swing, self._work)
        self._flags[0, :] = 0
        self._needs_reset = False
        if self.render_mode == "human":
            self.render()
        return self._obs[0].copy(), self._info(reset=True)

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.size != 1:
            raise ValueError(f"LadleCrane-v0: the action must have shape (1,), got shape {a.shape}")
        u = float(a.reshape(-1)[0])
        if not math.isfinite(u):
            raise ValueError(f"LadleCrane-v0: the action must be finite, got {u!r} (NaN or infinite)")
        if self._needs_reset:
            raise RuntimeError("LadleCrane-v0: call reset() before step()")
        self._cmd[0] = min(1.0, max(-1.0, u)) * self.max_acceleration
        env_step_serial(self._pk, self._state, self._cmd, self._task, self._ctrl, self._weights, self._obs,
                        self._out, self._flags, self._work, self._backup)
        flags = self._flags[0]
        info = self._info()
        if self.render_mode == "human":
            self.render()
        return self._obs[0].copy(), info.pop("reward"), bool(flags[0]), bool(flags[1]), info

    def _info(self, reset: bool = False) -> dict[str, Any]:
        info = dict(zip(OUT_NAMES, self._out[0].tolist()))
        info["newton_iterations"] = int(info["newton_iterations"])
        if reset:
            del info["reward"]
        delivered = bool(self._task[0, T_DELIVERED] > 0.5)
        info["delivered"] = delivered
        info["is_success"] = delivered
        info["target"] = self.episode_target
        info["rope_length"] = self.episode_params.rope_length
        info["payload_mass"] = self.episode_params.payload_mass
        st = int(self._flags[0, F_STATUS])
        if st != STATUS_OK:
            info["physics_failure"] = FAILURE_NAMES.get(st, f"status {st}")
        return info

    # ------------------------------------------------------------------------------------------------------
    # The kernel row: how LadleCraneVectorEnv reuses this env's reset and state accessors on its own arrays.
    #: Names of the kernel arrays of one crane, in the order of :meth:`kernel_row` (see crane_env.envs.kernel).
    KERNEL_ROW = ("packed_params", "state", "task", "out", "obs", "work")

    def kernel_row(self) -> dict[str, np.ndarray]:
        """Copies of this env's kernel arrays (one crane: packed parameters, state, task, outputs,
        observation, Newton work space), keyed by :data:`KERNEL_ROW`.  LadleCraneVectorEnv resets its rows
        through this env's ``reset`` and copies them in with this, so both step exactly the same numbers."""
        arrays = (self._pk, self._state, self._task, self._out, self._obs, self._work)
        return {name: a[0].copy() for name, a in zip(self.KERNEL_ROW, arrays)}

    def load_kernel_row(self, packed_params: np.ndarray, state: np.ndarray, episode_params: CraneParams,
                        target: float) -> None:
        """Put one crane's packed parameters and state into this env (and the episode's parameters and
        target that ``physical_state`` and ``render`` read): the inverse of :meth:`kernel_row` for a
        LadleCraneVectorEnv row."""
        self._pk = np.array(packed_params, dtype=float).reshape(1, -1)
        self._state[0] = state
        self.episode_params = episode_params
        self.episode_target = float(target)

    def kernel_settings(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the (control settings, reward weights) arrays that every step of this env passes to the
        kernel: substeps, physics dt, Newmark beta and gamma, Newton tolerance and iterations; the weights in
        :data:`crane_env.envs.rewards.WEIGHT_NAMES` order."""
        return self._ctrl.copy(), self._weights.copy()

    def physical_state(self) -> dict[str, Any]:
        """The full generalised state in SI units: modal coordinates, swing angle, cabin spring stretch, and
        their rates and accelerations, plus the trolley kinematics."""
        n = self._n_modes
        s = self._state[0]
        m = n + 2
        y, dy, ddy = s[4:4 + m], s[4 + m:4 + 2 * m], s[4 + 2 * m:4 + 3 * m]
        return {"time": s[0], "trolley_position": s[1], "trolley_velocity": s[2], "trolley_acceleration": s[3],
                "modal_coordinates": y[:n].copy(), "modal_velocities": dy[:n].copy(),
                "modal_accelerations": ddy[:n].copy(), "swing_angle": y[n], "swing_rate": dy[n],
                "cabin_relative_displacement": y[n + 1]}

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("LadleCraneEnv.render() called without a render_mode; pass render_mode='rgb_array'"
                            " or 'human' to gymnasium.make")
            return None
        from .render import CraneRenderer

        if self._renderer is None:
            self._renderer = CraneRenderer(self.render_mode, fps=self.metadata["render_fps"])
        return self._renderer.draw(self)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
