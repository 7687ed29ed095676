"""``EnvConfig``: the validated arguments of ``LadleCrane-v0``, declared once with their defaults.

``LadleCraneEnv(**kwargs)`` and ``LadleCraneVectorEnv(num_envs, **kwargs)`` both build one ``EnvConfig(**kwargs)``
(the vector env's sub-envs share it).  Every check raises ``ValueError`` naming ``LadleCraneEnv.<argument>``, the
value and the allowed range (:mod:`crane_env.physics.checks`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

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
    NOMINAL_MOVE,
)

__all__ = ["EnvConfig"]

OWNER = "LadleCraneEnv"
#: |initial swing angle| must stay below this [rad].
MAX_SWING = 1.5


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
    #: Physics substeps per control step (control_dt / physics_dt).
    n_substeps: int = field(init=False)
    #: Control steps of an episode (ceil(episode_time_limit / control_dt)).
    max_episode_steps: int = field(init=False)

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
    def reward_weights(self) -> dict[str, float]:
        """{weight argument: value}, in :data:`crane_env.envs.rewards.WEIGHT_NAMES` order."""
        return {name: getattr(self, name) for name in WEIGHT_NAMES}
