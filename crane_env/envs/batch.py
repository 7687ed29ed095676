"""``CraneBatch``: the kernel arrays of B cranes that share one :class:`~crane_env.envs.config.EnvConfig` (the
rows of :mod:`crane_env.envs.kernel`), how both envs step them and read a crane's physical state."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..physics.lanes import LANES, chunk_arrays, put_params
from ..physics.params import packed_size
from .config import EnvConfig
from .kernel import (
    C_BETA,
    C_DT,
    C_FAST_TRIG,
    C_GAMMA,
    C_MAXITER,
    C_NSUB,
    C_TOL,
    CONTROL,
    EP_DELIVERED,
    EP_STEP,
    EPISODE,
    F_STATUS,
    F_TERMINATED,
    F_TRUNCATED,
    FLAGS,
    OUT,
    SET_AMAX,
    SET_HISTORY,
    SET_HOIST_AMAX,
    SET_HOIST_CONTROL,
    SET_HOIST_T0,
    SET_HOIST_VMAX,
    SET_JERK,
    SET_KNOCK_DURATION,
    SET_LATENCY,
    SET_MAX_STEPS,
    SET_N_OBSERVED,
    SET_NOISE,
    SET_OBS_OFFSET,
    SET_OBS_SCALE,
    SET_OBS_SELECT,
    SET_PERIOD,
    SET_POS_TOL,
    SET_RECORD,
    SET_RAIL_HI,
    SET_RAIL_LO,
    SET_ROPE_HI,
    SET_ROPE_LO,
    SET_SENSORS,
    SET_TERMINATE,
    SET_VEL_TOL,
    SET_VMAX,
    SETTINGS,
    STATE,
    STATUS_OK,
    TRACE,
    S_A,
    S_L,
    S_LD,
    S_T,
    S_V,
    S_X,
    env_step_rows_serial,
    env_step_serial,
    failure_name,
    lane_step_rows,
    sensor_size,
    state_size,
    work_array,
)
from .spec import N_QUANTITIES, QUANTITY_INDEX, QUANTITY_NAMES, observation_scaling

__all__ = ["CraneBatch", "control_row", "settings_row"]

#: Newmark's average-acceleration rule.
NEWMARK_BETA, NEWMARK_GAMMA = 0.25, 0.5


def settings_row(config: EnvConfig) -> np.ndarray:
    """The kernel's fixed per-env settings (``kernel.SETTINGS``) of an env with this configuration."""
    row = np.zeros(SETTINGS.size)
    row[SET_AMAX] = config.max_acceleration
    row[SET_VMAX] = config.max_speed
    row[SET_RAIL_LO], row[SET_RAIL_HI] = config.rail_limits
    row[SET_POS_TOL] = config.position_tolerance
    row[SET_VEL_TOL] = config.velocity_tolerance
    row[SET_MAX_STEPS] = config.max_episode_steps
    row[SET_TERMINATE] = 1.0 if config.terminate_on_delivery else 0.0
    row[SET_HOIST_VMAX] = config.hoist_max_speed
    row[SET_HOIST_AMAX] = config.hoist_max_acceleration
    row[SET_ROPE_LO], row[SET_ROPE_HI] = config.rope_length_limits
    row[SET_HOIST_T0] = config.hoist_start_time
    row[SET_HOIST_CONTROL] = 1.0 if config.hoist_control else 0.0
    row[SET_JERK] = math.inf if config.drive_jerk_limit is None else config.drive_jerk_limit
    row[SET_KNOCK_DURATION] = config.knock_duration
    row[SET_SENSORS] = 1.0 if config.sensors_active else 0.0
    row[SET_HISTORY] = config.history_length
    row[SET_N_OBSERVED] = len(config.observed)
    row[SET_RECORD] = 1.0 if config.record_substeps else 0.0
    offsets, scales = observation_scaling(config.params.beam_length, config.max_speed, QUANTITY_NAMES)
    row[SET_OBS_OFFSET:SET_OBS_OFFSET + N_QUANTITIES] = offsets
    row[SET_OBS_SCALE:SET_OBS_SCALE + N_QUANTITIES] = scales
    row[SET_OBS_SELECT:SET_OBS_SELECT + len(config.observed)] = [QUANTITY_INDEX[n] for n in config.observed]
    row[SET_NOISE:SET_NOISE + N_QUANTITIES] = config.noise_std
    row[SET_LATENCY:SET_LATENCY + N_QUANTITIES] = config.latency_substeps
    row[SET_PERIOD:SET_PERIOD + N_QUANTITIES] = config.period_substeps
    return row


def control_row(config: EnvConfig) -> np.ndarray:
    """The kernel's integration settings (``kernel.CONTROL``)."""
    row = np.zeros(CONTROL.size)
    row[C_NSUB] = config.n_substeps
    row[C_DT] = config.physics_dt
    row[C_BETA] = NEWMARK_BETA
    row[C_GAMMA] = NEWMARK_GAMMA
    row[C_TOL] = config.newton_tol
    row[C_MAXITER] = config.newton_max_iter
    row[C_FAST_TRIG] = 1.0 if config.fast_trig else 0.0
    return row


class CraneBatch:
    """The kernel arrays of ``size`` cranes configured by ``config`` (see :mod:`crane_env.envs.kernel`): ``pk``,
    ``state``, ``settings``, ``episode``, ``out``, ``obs``, ``flags``, ``work``, ``backup``, the commands ``cmd``
    [m/s^2] (column 0: trolley, 1: hoist), the sensors' history ``sensors`` and the shared ``ctrl`` and ``weights``.
    Rows are put in place by :func:`crane_env.envs.resets.reset_row`."""

    def __init__(self, config: EnvConfig, size: int, chunked: bool = True):
        n = config.params.n_modes
        self.config = config
        self.n_modes = n
        self.pk = np.zeros((size, packed_size(n)))
        self.state = np.zeros((size, state_size(n)))
        self.settings = np.tile(settings_row(config), (size, 1))
        self.episode = np.zeros((size, EPISODE.size))
        self.ctrl = control_row(config)
        self.weights = np.array(list(config.reward_weights.values()))
        self.cmd = np.zeros((size, 2))
        self.obs = np.zeros((size, len(config.observed)), dtype=np.float32)
        self.out = np.zeros((size, OUT.size))
        self.flags = np.zeros((size, FLAGS.size), dtype=np.int64)
        self.work = work_array(size, n)
        self.backup = np.zeros_like(self.state)
        self.sensors = np.zeros((size, sensor_size(config.history_length)))
        #: With ``record_substeps``: every substep's outputs of the last step (kernel.TRACE), (size, substeps, k).
        self.trace = np.zeros((size, config.n_substeps if config.record_substeps else 1, TRACE.size))
        #: The chunked step's storage (physics.lanes): the per-crane rows and the per-mode rows of every chunk of
        #: LANES cranes, and the step's per-lane rows (kernel.LANE_HEAD, kernel.SUBSTEP).  The state rows above stay
        #: the record of each crane; the step moves y, dy, ddy into the lanes and back.
        #: (None without ``chunked``: a batch stepped only crane by crane, as the single env's.)
        self.lanes = chunk_arrays(size, n) if chunked else None
        self.lane_steps = (np.zeros((self.lanes[0].shape[0], lane_step_rows(config.n_substeps), LANES)) if chunked
                           else None)
        #: The arguments of the crane-by-crane kernel.env_step_rows_serial / env_step_rows_parallel, in order.
        self.row_kernel_args = (self.pk, self.state, self.cmd, self.settings, self.episode, self.ctrl, self.weights,
                                self.obs, self.out, self.flags, self.work, self.backup, self.sensors, self.trace)
        #: The arguments of the chunked kernel.env_step_serial / env_step_parallel, in order (None without
        #: ``chunked``).
        self.kernel_args = (*self.row_kernel_args, *self.lanes, self.lane_steps) if chunked else None

    def set_params(self, i: int, packed: np.ndarray) -> None:
        """Crane i's packed parameters (``CraneParams.packed()``) into its row and its lane."""
        self.pk[i] = packed
        if self.lanes is not None:
            put_params(self.lanes[0], self.lanes[1], i, self.pk[i], self.n_modes)

    def step(self, kernel=None) -> None:
        """One control step of every crane at the commands in ``cmd`` by ``kernel`` (default: the chunked
        ``env_step_serial``; for a batch without chunks the crane-by-crane ``env_step_rows_serial``)."""
        if self.kernel_args is None:
            (kernel or env_step_rows_serial)(*self.row_kernel_args)
        else:
            (kernel or env_step_serial)(*self.kernel_args)

    # ---- reading the rows ------------------------------------------------------------------------------------
    @property
    def terminated(self) -> np.ndarray:
        return self.flags[:, F_TERMINATED].astype(np.bool_)

    @property
    def truncated(self) -> np.ndarray:
        """Truncated by the env's own ``episode_time_limit``."""
        return self.flags[:, F_TRUNCATED].astype(np.bool_)

    @property
    def steps(self) -> np.ndarray:
        """Control steps of each crane's episode so far (float64 view)."""
        return self.episode[:, EP_STEP]

    @property
    def delivered(self) -> np.ndarray:
        return self.episode[:, EP_DELIVERED] > 0.5

    @property
    def failed(self) -> np.ndarray:
        """Whether each crane's last step failed (Newton not converged / non-finite state)."""
        return self.flags[:, F_STATUS] != STATUS_OK

    def failure(self, i: int) -> str | None:
        """The name of crane i's physics failure on its last step, None if it did not fail."""
        status = int(self.flags[i, F_STATUS])
        return None if status == STATUS_OK else failure_name(status)

    def physical_state(self, i: int) -> dict[str, Any]:
        """Crane i's generalised state in SI units: trolley kinematics, modal coordinates, swing angle, cabin
        spring stretch, and their rates and accelerations."""
        n = self.n_modes
        m = n + 2
        s = self.state[i]
        y, dy, ddy = (s[STATE.array_offset(name, m):STATE.array_offset(name, m) + m] for name in STATE.arrays)
        return {"time": s[S_T], "trolley_position": s[S_X], "trolley_velocity": s[S_V],
                "trolley_acceleration": s[S_A], "modal_coordinates": y[:n].copy(), "modal_velocities": dy[:n].copy(),
                "modal_accelerations": ddy[:n].copy(), "swing_angle": y[n], "swing_rate": dy[n],
                "cabin_relative_displacement": y[n + 1], "pendulum_length": s[S_L], "pendulum_rate": s[S_LD]}
