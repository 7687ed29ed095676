"""The Gymnasium environment ``LadleCrane-v0``."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np

from .batch import CraneBatch
from .config import EnvConfig
from .kernel import (
    EP_DELIVERED,
    F_STATUS,
    F_TERMINATED,
    F_TRUNCATED,
    OUT_NAMES,
    STATUS_OK,
    TRACE_NAMES,
    env_step_rows_serial,
    failure_name,
)
from .resets import draw_episode, reset_row
from .spec import action_space, observation_space

__all__ = ["LadleCraneEnv"]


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
    (a_max, default 0.5 m/s^2); with ``hoist_control=True``, ``Box(-1, 1, (2,), float32)`` whose second entry
    is the hoist acceleration command as a fraction of ``hoist_max_acceleration``.  Actions outside [-1, 1] are clipped; NaN or infinite actions raise ValueError.
    The command is held over the control period ``dt`` (zero-order hold).

    Limits: the trolley speed never exceeds ``max_speed`` (v_max, default 1.2 m/s): the acceleration is cut to
    zero there.  The trolley never leaves the rails ``rail_limits`` (default (2.25, 26.25) m, the paper's x_s
    and l_b - x_e): once its stopping distance at a_max reaches a rail end, an end-limit brake overrides the
    command and decelerates it (at up to a_max) to stop at the rail end; at standstill on a
    rail end, commands towards it are ignored.  ``info["trolley_acceleration"]`` is the acceleration applied.

    ## Observation Space
    ``Box(-100, 100, (n,), float32)``: the n quantities named by ``observed`` (default: the first nine below,
    the observation of LadleCrane-v0), in this table's order.  Entry k is (quantity_k - offset_k) / scale_k,
    clipped to +-100, with the quantities declared once in :data:`crane_env.envs.spec.QUANTITIES` (the compiled
    step encodes from them, :func:`crane_env.envs.spec.decode_observation` decodes; a test checks this table
    against them):

    | idx | observation        | unit  | definition                             | scale | offset |
    |-----|--------------------|-------|----------------------------------------|-------|--------|
    | 0   | target_error       | m     | target - trolley position              | 10    | 0      |
    | 1   | trolley_position   | m     | x_c, along the beam                    | l_b/2 | l_b/2  |
    | 2   | trolley_velocity   | m/s   | v_c                                    | v_max | 0      |
    | 3   | swing_angle        | rad   | theta (+: payload ahead of trolley)    | 0.1   | 0      |
    | 4   | swing_rate         | rad/s | d theta / dt                           | 0.1   | 0      |
    | 5   | midspan_deflection | m     | w(l_b/2), down, from the unloaded beam | 0.05  | 0      |
    | 6   | midspan_velocity   | m/s   | d w(l_b/2) / dt                        | 0.05  | 0      |
    | 7   | cabin_acceleration | m/s^2 | vertical cabin acceleration, down      | 1     | 0      |
    | 8   | rope_length        | m     | rope paid out, l_r (hoist encoder)     | 10    | 0      |
    | 9   | rope_rate          | m/s   | d l_r / dt (hoist encoder)             | 0.2   | 0      |
    | 10  | rope_target_error  | m     | target rope length - rope length       | 10    | 0      |
    | 11  | payload_mass       | kg    | m_p (load cell)                        | 20000 | 0      |

    Sensors: by default the observation is the true state.  ``sensor_noise`` ({quantity: std in its SI unit}),
    ``sensor_latency`` ({quantity: s}) and ``sensor_period`` ({quantity: s}, default the control period) make it
    what sensors report: every quantity is sampled every period (from the reset on), a sample is seen
    ``latency`` later (before the first delayed sample arrives, the reset's), with Gaussian noise drawn once per
    sample (a sample held over several control steps keeps its noise).  target_error and rope_target_error
    follow from the measured trolley position and rope length.  Latencies and periods are whole multiples of
    ``physics_dt``.  The noise comes from a key drawn from the env's ``np_random`` at each reset (same seed, same
    noise).  ``info`` always carries the true state, and rewards and delivery use it.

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
    * after the end: as Gymnasium asks, call ``reset()`` once a step returned ``terminated`` or ``truncated``.
      ``step()`` then raises ``RuntimeError`` ("the episode has ended ... call reset()") instead of running on
      from a delivered, failed or timed-out state.  This concerns the env's own ends; a truncation by
      ``gymnasium.make``'s ``TimeLimit`` wrapper (``max_episode_steps``) is the wrapper's, the env underneath has
      not ended (with the registered defaults both fall on step 900).

    ## Arguments
    Keyword arguments only, validated by :class:`crane_env.envs.config.EnvConfig` (which declares the defaults);
    each is also an attribute of the env (``env.max_speed``), with ``n_substeps``, ``max_episode_steps`` and
    ``reward_weights`` derived from them.  ``render_mode`` is the env's own.  A ``physics_dt`` that cannot resolve
    the model (10 steps per swing period and per first beam mode period; 0.0374 s for Table 1) is rejected, for
    the shortest pendulum the randomisation, the hoist and the length offset allow too.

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
    | initial_swing_angle, initial_swing_rate    | 0 rad, 0 rad/s   | payload's initial swing               |
    | rope_length_range, payload_mass_range,     | None             | (low, high) ranges of uniform         |
    | target_range, initial_swing_range,         |                  | randomisation at each reset (m, kg,   |
    | start_range, initial_swing_rate_range      |                  | m, rad, m, rad/s)                     |
    | progress_weight ... failure_penalty        | see rewards.py   | reward weights                        |
    | newton_tol, newton_max_iter                | 1e-10, 25        | Newton convergence per substep        |
    | fast_trig                                  | True             | inline sin/cos (1 ulp of libm) in the |
    |                                            |                  | equations; False: libm, simulate()'s  |
    | target_rope_length                         | None             | rope length [m] to hoist to (None:    |
    |                                            |                  | keep the start length)                |
    | target_rope_length_range                   | None             | (low, high) [m], drawn per episode    |
    | hoist_probability                          | 1.0              | share of episodes that hoist when     |
    |                                            |                  | target_rope_length_range is set       |
    | hoist_max_speed, hoist_max_acceleration    | 0.15 m/s, 0.2    | the hoist's limits (m/s, m/s^2)       |
    | rope_length_limits                         | (0.1, 100) m     | the hoist's travel limits (rope)      |
    | hoist_start_time                           | 0 s              | when the automatic hoist move starts  |
    | hoist_control                              | False            | True: a 2nd action commands the hoist |
    | drive_delay, drive_delay_range             | 0 s, None        | the drive's dead time [s]             |
    | drive_time_constant,                       | 0 s, None        | the drive's first-order lag [s]       |
    | drive_time_constant_range                  |                  |                                       |
    | drive_jerk_limit                           | None             | max rate of the drive output [m/s^3]  |
    | observed                                   | None (9 above)   | names of the observed quantities      |
    | sensor_noise, sensor_latency,              | None             | {quantity: std [SI]}, {quantity: s},  |
    | sensor_period                              |                  | {quantity: s} (see Observation Space) |
    | pendulum_length_offset,                    | 0 m, None        | pendulum length - rope length [m]     |
    | pendulum_length_offset_range               |                  | (unknown to the controller)           |
    | knock_rate                                 | 0 /s             | mean knocks per second (Poisson)      |
    | knock_impulse_range                        | (200, 1500) N s  | impulse of a knock, random sign       |
    | knock_duration                             | 0.2 s            | a knock pushes with J / duration      |
    | record_substeps                            | False            | keep every physics substep's outputs  |
    |                                            |                  | of the last step (substep_trace())    |
    | render_mode                                | None             | "human" or "rgb_array"                |

    Field conditions (``LadleCraneField-v0`` turns them all on; with the defaults the crane is the paper's):

    * hoisting: the rope length l_r changes from its start (``params.rope_length`` or ``rope_length_range``) to
      ``target_rope_length`` on a trapezoidal move at the hoist's limits from ``hoist_start_time``, while the
      trolley travels; with ``hoist_control`` the action's 2nd entry commands the hoist acceleration (/
      ``hoist_max_acceleration``), cut by the hoist's speed limit and travel limits as the trolley's.  Delivery
      then also needs the rope at its target length (within ``position_tolerance``) and still.
    * the drive: the trolley takes the command delayed by ``drive_delay`` and through a first-order lag of
      ``drive_time_constant`` (exact mean over each physics substep), then rate-limited by ``drive_jerk_limit``,
      then cut by the speed and rail limits.  ``info["drive_acceleration"]`` is the drive's output,
      ``info["trolley_acceleration"]`` what the trolley does.
    * the pendulum length is the rope length plus ``pendulum_length_offset`` (hook block, rigging, the ladle's
      centre of mass); the rope_length observation is the hoist encoder's, the physics uses the pendulum.
    * knocks: horizontal force pulses on the payload; ``info["payload_force"]`` [N].

    ``reset(options=...)`` accepts ``rope_length``, ``payload_mass``, ``target``, ``start``,
    ``initial_swing_angle``, ``initial_swing_rate``, ``target_rope_length``, ``pendulum_length_offset``,
    ``drive_delay``, ``drive_time_constant`` and ``knocks`` (a sequence of (time [s], impulse [N s]) pairs) to fix
    those values for one episode (overriding randomisation).

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(self, *, render_mode: str | None = None, **kwargs: Any):
        #: The validated arguments (all of them are also attributes of the env: ``env.max_speed``, ...).
        self.config = EnvConfig(**kwargs)
        vars(self).update({f.name: getattr(self.config, f.name) for f in dataclasses.fields(self.config)})
        self.reward_weights = self.config.reward_weights
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"LadleCraneEnv.render_mode = {render_mode!r} must be one of "
                             f"{self.metadata['render_modes']} or None")
        self.render_mode = render_mode
        self.dt = self.control_dt
        self.action_space = action_space(self.config.action_size)
        self.observation_space = observation_space(len(self.config.observed))
        self._batch = CraneBatch(self.config, 1, chunked=False)
        # Row views read on every step (the batch's arrays never move).
        self._flags_row = self._batch.flags[0]
        self._episode_row = self._batch.episode[0]
        self.episode_params = self.params
        self.episode_target = self.target
        self._renderer = None
        self._not_steppable = "call reset() before step()"

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        episode = draw_episode(self.config, self.np_random, options)
        reset_row(self._batch, 0, episode)
        self.episode_params = episode.params
        self.episode_target = episode.target
        self._not_steppable = None
        if self.render_mode == "human":
            self.render()
        return self._batch.obs[0].copy(), self._info(reset=True)

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        size = self.config.action_size
        if a.size != size:
            raise ValueError(f"LadleCrane-v0: the action must have shape ({size},), got shape {a.shape}")
        a = a.reshape(-1)
        u = float(a[0])
        if not math.isfinite(u) or (size == 2 and not math.isfinite(float(a[1]))):
            raise ValueError(f"LadleCrane-v0: the action must be finite, got {a.tolist()!r} (NaN or infinite)")
        if self._not_steppable:
            raise RuntimeError(f"LadleCrane-v0: {self._not_steppable}")
        batch = self._batch
        cmd = batch.cmd[0]
        cmd[0] = min(1.0, max(-1.0, u)) * self.max_acceleration
        if size == 2:
            cmd[1] = min(1.0, max(-1.0, float(a[1]))) * self.hoist_max_acceleration
        env_step_rows_serial(*batch.row_kernel_args)  # one crane: the crane-by-crane step (the vector env's
        # chunked step computes the same numbers, tests/test_chunk_step.py; one lane of a chunk ran 15 % slower)
        flags = self._flags_row
        terminated, truncated = bool(flags[F_TERMINATED]), bool(flags[F_TRUNCATED])
        if terminated or truncated:
            self._not_steppable = ("the episode has ended (the last step returned terminated or truncated); call "
                                   "reset() to start a new one")
        info = self._info()
        if self.render_mode == "human":
            self.render()
        return batch.obs[0].copy(), info.pop("reward"), terminated, truncated, info

    def _info(self, reset: bool = False) -> dict[str, Any]:
        info = dict(zip(OUT_NAMES, self._batch.out[0].tolist()))
        info["newton_iterations"] = int(info["newton_iterations"])
        if reset:
            del info["reward"]
        delivered = bool(self._episode_row[EP_DELIVERED] > 0.5)
        info["delivered"] = delivered
        info["is_success"] = delivered
        info["target"] = self.episode_target
        info["payload_mass"] = self.episode_params.payload_mass
        status = int(self._flags_row[F_STATUS])
        if status != STATUS_OK:
            info["physics_failure"] = failure_name(status)
        return info

    def substep_trace(self) -> dict[str, np.ndarray]:
        """With ``record_substeps=True``: the outputs at the end of every physics substep of the last step,
        {name: array (n_substeps,)} (names: :data:`crane_env.envs.kernel.TRACE_NAMES`, SI units as in info)."""
        if not self.record_substeps:
            raise RuntimeError("LadleCrane-v0: substep_trace() needs record_substeps=True")
        return dict(zip(TRACE_NAMES, self._batch.trace[0].T.copy()))

    def physical_state(self) -> dict[str, Any]:
        """The full generalised state in SI units: modal coordinates, swing angle, cabin spring stretch, and
        their rates and accelerations, plus the trolley kinematics."""
        return self._batch.physical_state(0)

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("LadleCraneEnv.render() called without a render_mode; pass render_mode='rgb_array'"
                            " or 'human' to gymnasium.make")
            return None
        from .render import CraneRenderer

        if self._renderer is None:
            self._renderer = CraneRenderer(self.render_mode, fps=self.metadata["render_fps"])
        return self._renderer.draw(self.episode_params, self.physical_state(), self.rail_limits,
                                   self.episode_target)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
