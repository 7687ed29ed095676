"""``EnvConfig``: the validated arguments of ``LadleCrane-v0``, declared once with their defaults.

``LadleCraneEnv(**kwargs)`` and ``LadleCraneVectorEnv(num_envs, **kwargs)`` both build one ``EnvConfig(**kwargs)``
(the vector env's sub-envs share it).  Every check raises ``ValueError`` naming ``LadleCraneEnv.<argument>``, the
value and the allowed range (:mod:`crane_env.physics.checks`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..physics import checks
from ..physics.params import CraneParams, check_time_step
from .rewards import DEFAULT_WEIGHTS, WEIGHT_NAMES
from .spec import (
    DEFAULT_CONTROL_DT,
    DEFAULT_MAX_ACCELERATION,
    DEFAULT_MAX_SPEED,
    DEFAULT_PHYSICS_DT,
    DEFAULT_RAIL_LIMITS,
    DELIVERY_TOLERANCE,
    N_QUANTITIES,
    NOMINAL_MOVE,
    QUANTITY_INDEX,
    SENSED_QUANTITIES,
    observed_names,
)

__all__ = ["EnvConfig"]

OWNER = "LadleCraneEnv"
#: |initial swing angle| must stay below this [rad].
MAX_SWING = 1.5
#: |initial swing rate| at most [rad/s].
MAX_SWING_RATE = 2.0
#: Command slots of the drive's dead-time buffer (the kernel's episode row); the dead time is at most
#: CMD_SLOTS - 2 control periods.
CMD_SLOTS = 32
#: Knocks per episode at most (slots of the kernel's episode row).
MAX_KNOCKS = 8
#: Longest sensor latency or sample period [s].
MAX_SENSOR_DELAY = 10.0


@dataclass(frozen=True)
class EnvConfig:
    """The arguments of LadleCraneEnv (see its docstring's table), validated and converted; ``params=None``
    means ``CraneParams()``.  Derived: ``n_substeps``, ``max_episode_steps`` and ``reward_weights``."""

    params: CraneParams | None = None
    start: float = NOMINAL_MOVE["start"]
    target: float = NOMINAL_MOVE["target"]
    rail_limits: tuple[float, float] = DEFAULT_RAIL_LIMITS
    max_acceleration: float = DEFAULT_MAX_ACCELERATION
    max_speed: float = DEFAULT_MAX_SPEED
    control_dt: float = DEFAULT_CONTROL_DT
    physics_dt: float = DEFAULT_PHYSICS_DT
    episode_time_limit: float = 90.0
    terminate_on_delivery: bool = True
    position_tolerance: float = DELIVERY_TOLERANCE
    velocity_tolerance: float = DELIVERY_TOLERANCE
    initial_swing_angle: float = 0.0
    rope_length_range: tuple[float, float] | None = None
    payload_mass_range: tuple[float, float] | None = None
    target_range: tuple[float, float] | None = None
    initial_swing_range: tuple[float, float] | None = None
    progress_weight: float = DEFAULT_WEIGHTS["progress_weight"]
    time_weight: float = DEFAULT_WEIGHTS["time_weight"]
    swing_weight: float = DEFAULT_WEIGHTS["swing_weight"]
    deflection_weight: float = DEFAULT_WEIGHTS["deflection_weight"]
    cabin_weight: float = DEFAULT_WEIGHTS["cabin_weight"]
    final_error_weight: float = DEFAULT_WEIGHTS["final_error_weight"]
    delivery_bonus: float = DEFAULT_WEIGHTS["delivery_bonus"]
    failure_penalty: float = DEFAULT_WEIGHTS["failure_penalty"]
    newton_tol: float = 1e-10
    newton_max_iter: int = 25
    #: The equations' sines and cosines from the inline approximation ``physics.trig.sin_cos`` (within 1 ulp of
    #: the C library's; vectorisable, so the vector env's lanes pack into SIMD) instead of libm (False: the numbers
    #: of ``physics.simulate`` to the last bit).
    fast_trig: bool = True
    # ---- field conditions (defaults: the ideal crane) --------------------------------------------------------
    start_range: tuple[float, float] | None = None
    target_rope_length: float | None = None
    target_rope_length_range: tuple[float, float] | None = None
    hoist_probability: float = 1.0
    hoist_max_speed: float = 0.15
    hoist_max_acceleration: float = 0.2
    rope_length_limits: tuple[float, float] = (0.1, 100.0)
    hoist_start_time: float = 0.0
    hoist_control: bool = False
    drive_delay: float = 0.0
    drive_delay_range: tuple[float, float] | None = None
    drive_time_constant: float = 0.0
    drive_time_constant_range: tuple[float, float] | None = None
    drive_jerk_limit: float | None = None
    observed: tuple[str, ...] | None = None
    sensor_noise: Mapping[str, float] | None = None
    sensor_latency: Mapping[str, float] | None = None
    sensor_period: Mapping[str, float] | None = None
    pendulum_length_offset: float = 0.0
    pendulum_length_offset_range: tuple[float, float] | None = None
    initial_swing_rate: float = 0.0
    initial_swing_rate_range: tuple[float, float] | None = None
    knock_rate: float = 0.0
    knock_impulse_range: tuple[float, float] = (200.0, 1500.0)
    knock_duration: float = 0.2
    record_substeps: bool = False
    #: Physics substeps per control step (control_dt / physics_dt).
    n_substeps: int = field(init=False)
    #: Control steps of an episode (ceil(episode_time_limit / control_dt)).
    max_episode_steps: int = field(init=False)
    #: Per quantity of spec.QUANTITIES: sensor noise std [SI], latency and sample period [physics substeps].
    noise_std: np.ndarray = field(init=False, repr=False, compare=False)
    latency_substeps: np.ndarray = field(init=False, repr=False, compare=False)
    period_substeps: np.ndarray = field(init=False, repr=False, compare=False)
    #: Whether the observation differs from the true state (noise, latency or a sample period).
    sensors_active: bool = field(init=False)
    #: Substeps of sensor history the kernel keeps.
    history_length: int = field(init=False)

    def __post_init__(self) -> None:
        def put(name, value):
            object.__setattr__(self, name, value)

        params = CraneParams() if self.params is None else self.params
        if not isinstance(params, CraneParams):
            raise ValueError(f"{OWNER}.params must be a CraneParams, got {type(params).__name__}")
        put("params", params)
        if self.rail_limits is None:
            raise ValueError(f"{OWNER}.rail_limits must be a (low, high) pair, got None")
        rails = checks.pair(OWNER, "rail_limits", self.rail_limits, low=0.0, high=params.beam_length,
                            unit="m (within the beam)")
        if not rails[1] > rails[0]:
            raise ValueError(f"{OWNER}.rail_limits = {self.rail_limits!r} must have low < high")
        put("rail_limits", rails)
        put("start", self.on_rails("start", self.start))
        put("target", self.on_rails("target", self.target))
        put("max_acceleration", checks.positive(OWNER, "max_acceleration", self.max_acceleration, "m/s^2"))
        put("max_speed", checks.positive(OWNER, "max_speed", self.max_speed, "m/s"))
        control_dt = checks.positive(OWNER, "control_dt", self.control_dt, "s")
        physics_dt = checks.positive(OWNER, "physics_dt", self.physics_dt, "s")
        ratio = control_dt / physics_dt
        n_sub = int(round(ratio))
        if n_sub < 1 or abs(ratio - n_sub) > 1e-9 * max(1.0, ratio):
            raise ValueError(f"{OWNER}.control_dt = {self.control_dt!r} s must be a whole multiple (>= 1) of "
                             f"physics_dt = {self.physics_dt!r} s")
        put("control_dt", control_dt)
        put("physics_dt", check_time_step(OWNER, "physics_dt", physics_dt, params))
        put("n_substeps", n_sub)
        limit = checks.positive(OWNER, "episode_time_limit", self.episode_time_limit, "s")
        put("episode_time_limit", limit)
        put("max_episode_steps", int(math.ceil(limit / control_dt - 1e-9)))
        put("terminate_on_delivery", bool(self.terminate_on_delivery))
        put("position_tolerance", checks.positive(OWNER, "position_tolerance", self.position_tolerance, "m"))
        put("velocity_tolerance", checks.positive(OWNER, "velocity_tolerance", self.velocity_tolerance, "m/s"))
        put("initial_swing_angle", self.swing("initial_swing_angle", self.initial_swing_angle))
        lo, hi = rails
        for name, low, high, unit in (("rope_length_range", 0.0, math.inf, "m"),
                                      ("payload_mass_range", 0.0, math.inf, "kg"),
                                      ("target_range", lo, hi, "m (within rail_limits)"),
                                      ("initial_swing_range", -MAX_SWING, MAX_SWING, "rad")):
            put(name, checks.pair(OWNER, name, getattr(self, name), low=low, high=high, unit=unit))
        for name, crane_field in (("rope_length_range", "rope_length"), ("payload_mass_range", "payload_mass")):
            bounds = getattr(self, name)
            for end in bounds or ():
                try:
                    params.replace(**{crane_field: end})
                except ValueError as exc:
                    raise ValueError(f"{OWNER}.{name} = {bounds!r}: {exc}") from None
        if self.rope_length_range is not None:
            self.check_rope(self.rope_length_range[0], "the shortest rope of rope_length_range")
        for name in WEIGHT_NAMES:
            put(name, checks.number(OWNER, name, getattr(self, name)))
        put("newton_tol", checks.positive(OWNER, "newton_tol", self.newton_tol))
        put("newton_max_iter", checks.integer(OWNER, "newton_max_iter", self.newton_max_iter, low=1))
        if not isinstance(self.fast_trig, (bool, np.bool_)):
            raise ValueError(f"{OWNER}.fast_trig = {self.fast_trig!r} must be True or False")
        put("fast_trig", bool(self.fast_trig))
        self._check_field_conditions(put)

    def _check_field_conditions(self, put) -> None:
        params = self.params
        lo, hi = self.rail_limits
        put("start_range", checks.pair(OWNER, "start_range", self.start_range, low=lo, high=hi,
                                       unit="m (within rail_limits)"))
        # hoist
        limits = checks.pair(OWNER, "rope_length_limits", self.rope_length_limits, low=0.1, high=100.0, unit="m")
        if limits is None or not limits[1] > limits[0]:
            raise ValueError(f"{OWNER}.rope_length_limits = {self.rope_length_limits!r} must be a (low, high) "
                             f"pair with 0.1 <= low < high <= 100 m")
        put("rope_length_limits", limits)
        rope_unit = f"m (within rope_length_limits {limits})"
        if self.target_rope_length is not None:
            put("target_rope_length", checks.number(OWNER, "target_rope_length", self.target_rope_length,
                                                    low=limits[0], high=limits[1], unit=rope_unit))
        put("target_rope_length_range", checks.pair(OWNER, "target_rope_length_range", self.target_rope_length_range,
                                                    low=limits[0], high=limits[1], unit=rope_unit))
        for name, bounds in (("params.rope_length", (params.rope_length,)),
                             ("rope_length_range", self.rope_length_range or ())):
            for value in bounds:
                if not limits[0] <= value <= limits[1]:
                    raise ValueError(f"{OWNER}.{name}: rope length {value!r} m is outside rope_length_limits "
                                     f"{limits} m")
        put("hoist_probability", checks.number(OWNER, "hoist_probability", self.hoist_probability, low=0.0,
                                               high=1.0))
        put("hoist_max_speed", checks.positive(OWNER, "hoist_max_speed", self.hoist_max_speed, "m/s"))
        put("hoist_max_acceleration", checks.positive(OWNER, "hoist_max_acceleration", self.hoist_max_acceleration,
                                                      "m/s^2"))
        put("hoist_start_time", checks.number(OWNER, "hoist_start_time", self.hoist_start_time, low=0.0, unit="s"))
        put("hoist_control", bool(self.hoist_control))
        # drive
        longest = (CMD_SLOTS - 2) * self.control_dt
        put("drive_delay", checks.number(OWNER, "drive_delay", self.drive_delay, low=0.0, high=longest,
                                         unit=f"s (at most {CMD_SLOTS - 2} control periods)"))
        put("drive_delay_range", checks.pair(OWNER, "drive_delay_range", self.drive_delay_range, low=0.0,
                                             high=longest, unit="s"))
        put("drive_time_constant", checks.number(OWNER, "drive_time_constant", self.drive_time_constant, low=0.0,
                                                 high=60.0, unit="s"))
        put("drive_time_constant_range", checks.pair(OWNER, "drive_time_constant_range",
                                                     self.drive_time_constant_range, low=0.0, high=60.0, unit="s"))
        if self.drive_jerk_limit is not None:
            put("drive_jerk_limit", checks.positive(OWNER, "drive_jerk_limit", self.drive_jerk_limit, "m/s^3"))
        # length offset, initial swing rate, knocks
        put("pendulum_length_offset", checks.number(OWNER, "pendulum_length_offset", self.pendulum_length_offset,
                                                    low=-5.0, high=10.0, unit="m"))
        put("pendulum_length_offset_range", checks.pair(OWNER, "pendulum_length_offset_range",
                                                        self.pendulum_length_offset_range, low=-5.0, high=10.0,
                                                        unit="m"))
        put("initial_swing_rate", checks.number(OWNER, "initial_swing_rate", self.initial_swing_rate,
                                                low=-MAX_SWING_RATE, high=MAX_SWING_RATE, unit="rad/s"))
        put("initial_swing_rate_range", checks.pair(OWNER, "initial_swing_rate_range", self.initial_swing_rate_range,
                                                    low=-MAX_SWING_RATE, high=MAX_SWING_RATE, unit="rad/s"))
        put("knock_rate", checks.number(OWNER, "knock_rate", self.knock_rate, low=0.0, high=10.0, unit="1/s"))
        impulses = checks.pair(OWNER, "knock_impulse_range", self.knock_impulse_range, low=0.0, high=1e7, unit="N s")
        if impulses is None:
            raise ValueError(f"{OWNER}.knock_impulse_range must be a (low, high) pair of impulses [N s], got None")
        put("knock_impulse_range", impulses)
        duration = checks.number(OWNER, "knock_duration", self.knock_duration, low=self.physics_dt, high=10.0,
                                 unit="s (at least physics_dt)")
        if abs(duration / self.physics_dt - round(duration / self.physics_dt)) > 1e-9 * max(1.0, duration):
            raise ValueError(f"{OWNER}.knock_duration = {self.knock_duration!r} s must be a whole multiple of "
                             f"physics_dt = {self.physics_dt:g} s")
        put("knock_duration", duration)
        put("record_substeps", bool(self.record_substeps))
        self._check_pendulum_lengths()
        self._check_sensors(put)

    def _check_pendulum_lengths(self) -> None:
        """The shortest pendulum the env can meet (shortest rope + smallest offset) must be >= 0.1 m and resolved
        by physics_dt."""
        ropes = [self.params.rope_length, *(self.rope_length_range or ()), *(self.target_rope_length_range or ())]
        if self.target_rope_length is not None:
            ropes.append(self.target_rope_length)
        if self.hoist_control:
            ropes.append(self.rope_length_limits[0])
        offsets = [self.pendulum_length_offset, *(self.pendulum_length_offset_range or ())]
        shortest = min(ropes) + min(offsets)
        if shortest < 0.1:
            raise ValueError(f"{OWNER}: the shortest pendulum (rope {min(ropes):g} m + pendulum_length_offset "
                             f"{min(offsets):g} m) is {shortest:g} m; it must be >= 0.1 m")
        if shortest != self.params.rope_length:
            self.check_rope(shortest, "the shortest pendulum the hoist and the length offset allow")

    def _check_sensors(self, put) -> None:
        names = observed_names(self.observed)
        put("observed", names)
        noise = np.zeros(N_QUANTITIES)
        latency = np.zeros(N_QUANTITIES, dtype=np.int64)
        period = np.full(N_QUANTITIES, self.n_substeps, dtype=np.int64)
        for arg, target, unit in (("sensor_noise", noise, "SI units of the quantity"),
                                  ("sensor_latency", latency, "s"), ("sensor_period", period, "s")):
            given = getattr(self, arg)
            if given is None:
                continue
            if not isinstance(given, Mapping):
                raise ValueError(f"{OWNER}.{arg} must be a dict {{quantity: value [{unit}]}}, got {given!r}")
            for name, value in given.items():
                if name not in SENSED_QUANTITIES:
                    raise ValueError(f"{OWNER}.{arg}: unknown quantity {name!r}; sensed quantities: "
                                     f"{', '.join(SENSED_QUANTITIES)} (target_error and rope_target_error follow "
                                     f"from trolley_position and rope_length)")
                k = QUANTITY_INDEX[name]
                if arg == "sensor_noise":
                    target[k] = checks.number(OWNER, f"{arg}[{name!r}]", value, low=0.0, unit=unit)
                else:
                    seconds = checks.number(OWNER, f"{arg}[{name!r}]", value, low=0.0, high=MAX_SENSOR_DELAY,
                                            low_open=arg == "sensor_period", unit="s")
                    substeps = round(seconds / self.physics_dt)
                    if abs(seconds - substeps * self.physics_dt) > 1e-9 * max(1.0, seconds):
                        raise ValueError(f"{OWNER}.{arg}[{name!r}] = {value!r} s must be a whole multiple of "
                                         f"physics_dt = {self.physics_dt:g} s")
                    target[k] = substeps
            put(arg, dict(given))
        put("noise_std", noise)
        put("latency_substeps", latency)
        put("period_substeps", period)
        active = bool(np.any(noise > 0.0) or np.any(latency > 0) or np.any(period != self.n_substeps))
        put("sensors_active", active)
        put("history_length", int(np.max(latency + period)) + 1 if active else 1)

    # ---- checks of per-episode values (reset options use them too) -----------------------------------------------
    def on_rails(self, name: str, value) -> float:
        """A trolley position within ``rail_limits``."""
        lo, hi = self.rail_limits
        return checks.number(OWNER, name, value, low=lo, high=hi, unit="m (within the rails)")

    def check_rope(self, rope_length: float, what: str) -> None:
        """``physics_dt`` must resolve the payload swing with a rope of ``rope_length`` [m] too."""
        check_time_step(OWNER, f"physics_dt (with {what}, {rope_length:g} m)", self.physics_dt,
                        self.params.replace(rope_length=rope_length))

    @staticmethod
    def swing(name: str, value) -> float:
        """A swing angle in (-MAX_SWING, MAX_SWING) rad."""
        return checks.number(OWNER, name, value, low=-MAX_SWING, high=MAX_SWING, low_open=True, high_open=True,
                             unit="rad")

    # ---- derived ---------------------------------------------------------------------------------------------
    @property
    def action_size(self) -> int:
        """2 with ``hoist_control`` (trolley and hoist commands), else 1."""
        return 2 if self.hoist_control else 1

    @property
    def reward_weights(self) -> dict[str, float]:
        """{weight argument: value}, in :data:`crane_env.envs.rewards.WEIGHT_NAMES` order."""
        return {name: getattr(self, name) for name in WEIGHT_NAMES}
