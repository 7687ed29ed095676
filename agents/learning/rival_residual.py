"""Residual learning on a classical rival: the policy adds a correction to a closed-loop controller's command.

Under field conditions (``LadleCraneField-v0``) the best classical designs estimate what the sensors do not give
(the drive's dead time and lag, the pendulum length, the swing behind the camera's latency) and re-plan from the
estimate.  A policy that starts from such a rival only has to learn what the rival gets wrong.  At every control
step, for every env of a batch,

    u_rival = rival.predict(obs, state, episode_start)        (its command, a fraction of a_max)
    a       = clip(u_rival + residual_scale * clip(u_rl, -1, 1), -1, 1)

with u_rl the network's output; the rival's estimator is then told the command actually sent (``a``, not its
own), so that its drive model stays true under the correction.  The rival is built from the env: by default
:class:`agents.control.field_controllers.TrackingLQGController` (``zv_fast_lqg`` in the benchmark); any factory
``"package.module:name"`` called as ``name(env=<the crane env>, **controller_kwargs)`` that returns a
:class:`agents.control.controllers.Controller` with a per-env state works.

The network sees (:data:`FEATURES`, each group optional, in this order):

| group | entries | what |
|---|---|---|
| (always) | the env's observation | as the env gives it (already scaled to order one) |
| ``rival`` | 1 | u_rival, the command the correction is added to |
| ``estimate`` | 8 | the rival's estimator (:meth:`agents.control.estimation.FieldEstimator.estimates`): distance to the target from the estimated trolley position / 10 m, estimated speed / v_max, drive output / a_max, swing angle and rate (predicted past the camera's latency) / 0.1 rad, 0.1 rad/s, pendulum length (rope + identified offset) / 10 m, identified dead time / 0.2 s and lag / 0.5 s |
| ``fine`` | 4 | tanh of the estimated distance / 0.25 m, speed / (0.1 v_max), payload offset l theta / 0.02 m and its rate / 0.02 m/s (the last centimetres, as :func:`agents.learning.features.fine_features`) |
| ``history`` | 2 | the two previous commands sent (fractions of a_max): what is still in the drive's dead time (at most 0.2 s) |
| ``time`` | 1 | time since the episode start / the episode time limit |

With ``gate="band"`` (default None: off) one more input follows, the gate g in [0, 1], and the correction is
multiplied by it: ``a = clip(u_rival + residual_scale * g * clip(u_rl, -1, 1), -1, 1)``.  g is 0 while the rival's
estimate says the payload is in the done band and the rival is past its plan (in its regulation / hold phase:
for a rival with a plan, :class:`~agents.control.field_controllers.TrackingLQGController`, from the plan's end on;
a rival without one is always in it), and rises smoothly to 1 outside it:

    r = max(|d|, |v|, |l theta|, |l theta'|) / gate_tolerance      (the estimated distance to the target [m],
        speed [m/s], payload offset [m] and its rate [m/s])
    g = 1 ("band") or 0 ("after_plan")          before the plan's end
    g = smoothstep((r - 1) / gate_width)        after it (0 for r <= 1, 1 for r >= 1 + gate_width)

so that a policy cannot disturb a payload the rival already holds still while it waits for the hoist, the camera
or the 5 s hold.  ``gate="after_plan"`` closes the gate before the plan's end too (g = 0 there): the rival moves
the payload alone and the policy only helps the regulation (the end of the move, knocks) outside the band;
``gate="after_knock"`` also keeps it closed until the rival's estimator has taken a camera sample as a knock
(``estimates()["knocks"] > 0``): the policy acts only in the recovery after a knock; ``gate="after_settle"``
keeps it closed until the rival's estimate has been in the band (r <= 1) for ``settle_time`` seconds in a row after
the plan's end: the policy acts only once the payload, held still, has been disturbed again (a knock, whether or
not the estimator's knock test fires: a small knock on a heavy payload does not).  The
residual penalty is charged on the correction actually applied (g clip(u_rl)).  The rope is not part of the
band: the hoist runs on its own, the trolley command cannot hurry it.  The gate is the last network input, so
the wrapper and the predictor apply the same factor (the plain ``predict(obs)`` loop too).

``estimate`` and ``fine`` (and the gate) need a rival with a FieldEstimator (``rival.estimator``, whose state is the first
``estimator.state_size`` columns of the rival's state, as in the LQG controllers).

* :class:`RivalInputs`: one step of the composition for a batch (the rival's command and the network's inputs,
  then the command sent), shared by training and evaluation;
* :class:`RivalResidual`: the training-time SB3 ``VecEnvWrapper`` (``vec_env_wrapper`` of a recipe; works over the
  batched env of ``train.py --vec batched``, and over DummyVecEnv);
* :class:`RivalResidualPredictor`: the evaluation-time composition around a network, with SB3's ``predict`` on
  raw observations (``load_policy`` builds one for a model trained under RivalResidual).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

import numpy as np
from gymnasium import spaces

from crane_env.physics.checks import number

from ..control.episodes import EpisodeStarts
from .residual_policy import compose
from .residual_policy import _check_scale as residual_scale_checked
from .vec_wrappers import ResidualVecEnvWrapper

__all__ = ["DEFAULT_RIVAL", "ESTIMATE_SCALES", "FEATURES", "FEATURE_SIZES", "GATES", "RivalInputs", "RivalResidual",
           "RivalResidualPredictor", "crane_env_of", "make_rival"]

#: The default rival: the benchmark's ``zv_fast_lqg``.
DEFAULT_RIVAL = "agents.control.field_controllers:TrackingLQGController"
#: Feature groups of the network's input after the observation, in order (module docstring).
FEATURES = ("rival", "estimate", "fine", "history", "time")
FEATURE_SIZES = {"rival": 1, "estimate": 8, "fine": 4, "history": 2, "time": 1}
#: Scales of the ``estimate`` group [SI]: distance, pendulum length [m], swing angle [rad], rate [rad/s],
#: dead time and lag [s] (speed and drive output are scaled by v_max and a_max).
ESTIMATE_SCALES = {"distance": 10.0, "swing_angle": 0.1, "swing_rate": 0.1, "pendulum_length": 10.0,
                   "drive_delay": 0.2, "drive_time_constant": 0.5}
#: Scales of the ``fine`` group [m, fraction of v_max, m, m/s].
FINE_SCALES = {"distance": 0.25, "speed": 0.1, "offset": 0.02, "offset_rate": 0.02}
_HISTORY = FEATURE_SIZES["history"]
#: Per-env state after the rival's: [steps since the episode start, last commands ..., steps in the band since
#: the plan's end (``after_settle``; kept at its threshold once reached)].
_EXTRA = 2 + _HISTORY
#: The gates of ``RivalResidual(gate=...)`` (None: no gate).
GATES = ("band", "after_plan", "after_knock", "after_settle")


class _ConfigHolder:
    """Stands for an env whose configuration is all a controller reads (``env.config``)."""

    def __init__(self, config):
        self.config = config
        self.unwrapped = self


def crane_env_of(venv):
    """The crane env under an SB3 VecEnv, as a controller's ``env=`` takes it: the LadleCraneVectorEnv of the
    batched env, the first LadleCraneEnv of a DummyVecEnv, else an object holding the sub-envs' ``config``."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from .sb3_vec_env import BatchedCraneVecEnv

    base = venv.unwrapped
    if isinstance(base, BatchedCraneVecEnv):
        return base.venv
    if isinstance(base, DummyVecEnv):
        return base.envs[0].unwrapped
    return _ConfigHolder(venv.get_attr("config", [0])[0])


def make_rival(env, controller: str | Callable = DEFAULT_RIVAL, controller_kwargs: dict | None = None):
    """The rival for ``env`` (a crane env with a ``config``): ``controller`` is ``"package.module:name"`` or a
    callable, called as ``controller(env=env, **controller_kwargs)``."""
    if isinstance(controller, str):
        module_name, sep, attr = controller.partition(":")
        if not sep or not module_name or not attr:
            raise ValueError(f"RivalResidual.controller must be 'package.module:name', got {controller!r}")
        try:
            controller = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"RivalResidual.controller {controller!r}: {exc}") from exc
    rival = controller(env=env, **dict(controller_kwargs or {}))
    if not hasattr(rival, "predict") or not hasattr(rival, "state_size"):
        raise ValueError(f"RivalResidual: the controller {rival!r} has no predict() and state_size (an "
                         "agents.control.controllers.Controller)")
    return rival


class RivalInputs:
    """One step of the composition for a batch: the rival's command, the network's inputs, the command sent.

    Per-env state: a float64 array (n, :attr:`state_size`), the rival's state then [steps since the episode
    start, the last commands sent]; rows whose episode starts are zeroed, so nothing of an old episode leaks.

        u_rival, inputs, state = ri.inputs(obs, state, starts)    # before the network
        state = ri.commit(state, action)                          # the float32 action sent to the crane

    Args:
        env: the crane env the rival reads its configuration from (a LadleCraneEnv, LadleCraneVectorEnv, or an
            object with ``config``).
        controller, controller_kwargs: the rival (:func:`make_rival`).
        features: the feature groups (:data:`FEATURES`; any subset, kept in that order).
        gate, gate_tolerance, gate_width: the done-band gate (module docstring; None: off).  With a gate the
            inputs end with its value g, and :meth:`correction` is the correction it lets through.
        settle_time: ``gate="after_settle"``: how long [s] the estimate must stay in the band after the plan's
            end before the gate can open.
    """

    def __init__(self, env, controller: str | Callable = DEFAULT_RIVAL, controller_kwargs: dict | None = None,
                 features=FEATURES, gate: str | None = None, gate_tolerance: float = 0.02,
                 gate_width: float = 1.0, settle_time: float = 1.0):
        unknown = [f for f in features if f not in FEATURES]
        if unknown:
            raise ValueError(f"RivalResidual.features: unknown {unknown}; allowed: {list(FEATURES)}")
        self.features = tuple(f for f in FEATURES if f in features)
        self.controller_spec = controller if isinstance(controller, str) else getattr(controller, "__name__", "?")
        self.rival = make_rival(env, controller, controller_kwargs)
        self.config = getattr(env, "unwrapped", env).config
        self.estimator = getattr(self.rival, "estimator", None)
        if gate is not None and gate not in GATES:
            raise ValueError(f"RivalResidual.gate must be None or one of {list(GATES)}, got {gate!r}")
        self.gate = gate
        self.gate_tolerance = number("RivalResidual", "gate_tolerance", gate_tolerance, low=0.0, low_open=True,
                                     unit="(m, m/s)")
        self.gate_width = number("RivalResidual", "gate_width", gate_width, low=0.0, low_open=True)
        self.settle_time = number("RivalResidual", "settle_time", settle_time, low=0.0, unit="s")
        if self.gate is not None and self.estimator is None:
            raise ValueError(f"RivalResidual.gate needs a rival with a FieldEstimator (.estimator); {self.rival!r} "
                             "has none")
        if self.estimator is None and {"estimate", "fine"} & set(self.features):
            raise ValueError(f"RivalResidual.features 'estimate' and 'fine' need a rival with a FieldEstimator "
                             f"(.estimator); {self.rival!r} has none")
        self.rival_size = int(self.rival.state_size)
        if self.estimator is not None and self.estimator.state_size > self.rival_size:
            raise ValueError(f"RivalResidual: the rival's state ({self.rival_size} wide) must begin with its "
                             f"estimator's ({self.estimator.state_size} wide)")
        if self.rival_size == 0:
            raise ValueError(f"RivalResidual: the rival {self.rival!r} keeps no per-env state (state_size 0); "
                             "use a controller with one")
        self.state_size = self.rival_size + _EXTRA
        self.n_obs = len(self.config.observed)
        self.n_inputs = self.n_obs + sum(FEATURE_SIZES[f] for f in self.features) + (self.gate is not None)
        self.max_acceleration = float(self.rival.max_acceleration)
        self.max_speed = float(self.rival.max_speed)
        self.control_dt = float(self.rival.control_dt)
        self.time_scale = float(self.config.episode_time_limit)
        self.settle_steps = max(1, int(round(self.settle_time / self.control_dt)))
        self._settle_column = self.rival_size + 1 + _HISTORY

    def new_state(self, n: int) -> np.ndarray:
        return np.zeros((n, self.state_size))

    def inputs(self, obs, state, starts):
        """(u_rival (n,) float64, network inputs (n, n_inputs) float32, new state) for raw observations ``obs``
        (n, k), the per-env ``state`` (n, state_size) and the episode starts ``starts`` (bool (n,)).  With a gate
        the inputs' last column is its value (:meth:`gate_values`)."""
        o = np.asarray(obs, dtype=np.float64).reshape(-1, self.n_obs)
        n = o.shape[0]
        state = np.array(state, dtype=np.float64).reshape(n, self.state_size)
        starts = np.broadcast_to(np.asarray(starts, dtype=bool), (n,))
        state[starts] = 0.0
        action, rival_state = self.rival.predict(o, state=state[:, :self.rival_size], episode_start=starts)
        state[:, :self.rival_size] = rival_state
        u_rival = np.asarray(action, dtype=np.float64).reshape(n)
        columns = [o]
        if "rival" in self.features:
            columns.append(u_rival[:, None])
        est = None
        if self.estimator is not None and ("estimate" in self.features or "fine" in self.features
                                           or self.gate is not None):
            est = self._estimates(o, state)
        if "estimate" in self.features or "fine" in self.features:
            columns.extend(self._estimate_features(est))
        if "history" in self.features:
            columns.append(state[:, self.rival_size + 1:self.rival_size + 1 + _HISTORY])
        if "time" in self.features:
            columns.append((state[:, self.rival_size] * self.control_dt / self.time_scale)[:, None])
        if self.gate == "after_settle":
            self._count_settled(est, state)
        if self.gate is not None:
            columns.append(self._gate(est, state)[:, None])
        return u_rival, np.concatenate(columns, axis=1).astype(np.float32), state

    def _estimates(self, o, state) -> dict:
        es = np.ascontiguousarray(state[:, :self.estimator.state_size])
        est = self.estimator.estimates(es)
        q = self.rival.decode(o)
        est["distance"] = q["trolley_position"] + q["target_error"] - est["x"]  # target - estimated position
        return est

    def past_plan(self, state) -> np.ndarray:
        """Per env (bool (n,)): whether the rival is past its plan, in its regulation / hold phase (its own
        ``past_plan`` on its part of the state; a rival without a plan: always)."""
        rival_past_plan = getattr(self.rival, "past_plan", None)
        if rival_past_plan is None:
            return np.ones(state.shape[0], dtype=bool)
        return rival_past_plan(state[:, :self.rival_size])

    def _band_measure(self, est) -> np.ndarray:
        """r (n,): the estimate's distance from the done band in units of ``gate_tolerance`` (module docstring)."""
        length = est["pendulum_length"]
        return np.max(np.abs(np.stack([est["distance"], est["v"], length * est["swing_angle"],
                                       length * est["swing_rate"]], axis=1)), axis=1) / self.gate_tolerance

    def _count_settled(self, est, state) -> None:
        """``after_settle``: count the steps in a row the estimate is in the band past the plan (in ``state``),
        up to ``settle_steps``, which then stays."""
        c = state[:, self._settle_column]
        inside = self.past_plan(state) & (self._band_measure(est) <= 1.0)
        state[:, self._settle_column] = np.where(c >= self.settle_steps, c, np.where(inside, c + 1.0, 0.0))

    def settled(self, state) -> np.ndarray:
        """Per env (bool (n,)): ``after_settle``'s condition, the estimate held in the band for ``settle_time``
        after the plan's end (at some time of the episode so far)."""
        return np.asarray(state)[:, self._settle_column] >= self.settle_steps

    def _gate(self, est, state) -> np.ndarray:
        """The gate g (n,) in [0, 1] (module docstring)."""
        r = self._band_measure(est)
        s = np.clip((r - 1.0) / self.gate_width, 0.0, 1.0)
        g = s * s * (3.0 - 2.0 * s)
        g = np.where(self.past_plan(state), g, 1.0 if self.gate == "band" else 0.0)
        if self.gate == "after_knock":
            g = np.where(est["knocks"] > 0, g, 0.0)
        elif self.gate == "after_settle":
            g = np.where(self.settled(state), g, 0.0)
        return g

    def gate_values(self, inputs) -> np.ndarray:
        """The gate's value per env (n,) from network inputs (their last column; ones without a gate)."""
        x = np.asarray(inputs)
        if self.gate is None:
            return np.ones(x.shape[0])
        return x[:, -1].astype(np.float64)

    def correction(self, inputs, u_rl) -> np.ndarray:
        """The correction applied, in units of residual_scale: gate * clip(u_rl, -1, 1), (n,) float64."""
        u = np.clip(np.asarray(u_rl, dtype=np.float64).reshape(-1), -1.0, 1.0)
        return u if self.gate is None else self.gate_values(inputs) * u

    def _estimate_features(self, est) -> list:
        distance = est["distance"]
        length = est["pendulum_length"]
        out = []
        if "estimate" in self.features:
            s = ESTIMATE_SCALES
            out.append(np.stack([distance / s["distance"], est["v"] / self.max_speed,
                                 est["drive_acceleration"] / self.max_acceleration,
                                 est["swing_angle"] / s["swing_angle"], est["swing_rate"] / s["swing_rate"],
                                 length / s["pendulum_length"], est["drive_delay"] / s["drive_delay"],
                                 est["drive_time_constant"] / s["drive_time_constant"]], axis=1))
        if "fine" in self.features:
            f = FINE_SCALES
            out.append(np.tanh(np.stack([distance / f["distance"], est["v"] / (f["speed"] * self.max_speed),
                                         length * est["swing_angle"] / f["offset"],
                                         length * est["swing_rate"] / f["offset_rate"]], axis=1)))
        return out

    def commit(self, state: np.ndarray, action) -> np.ndarray:
        """Tell the rival's estimator the command sent (``action``: the float32 fractions of a_max the env
        gets), push it into the history and count the step; returns the state (updated in place)."""
        a = np.asarray(action, dtype=np.float32).reshape(state.shape[0]).astype(np.float64)
        if self.estimator is not None:
            es = np.ascontiguousarray(state[:, :self.estimator.state_size])
            self.estimator.record_command(es, a * self.max_acceleration)  # as LQGController records its own
            state[:, :self.estimator.state_size] = es
        h = self.rival_size + 1
        state[:, h + 1:h + _HISTORY] = state[:, h:h + _HISTORY - 1]
        state[:, h] = a
        state[:, self.rival_size] += 1.0
        return state


def _check_scale(value) -> float:
    return residual_scale_checked(value, "RivalResidual")


class RivalResidual(ResidualVecEnvWrapper):
    """Training-time VecEnv wrapper: the agent's action is a correction to a classical rival's command (module
    docstring), for every env of the batch; the rival's per-env state restarts when an env resets.

    Args:
        venv: a VecEnv of crane envs (the batched env of ``train.py --vec batched``, or a DummyVecEnv).
        controller: the rival, ``"package.module:name"`` (default :data:`DEFAULT_RIVAL`, the benchmark's
            ``zv_fast_lqg``), called as ``name(env=<crane env>, **controller_kwargs)``.
        controller_kwargs: its arguments.
        features: the network's feature groups after the observation (:data:`FEATURES`).
        residual_scale: the correction's range, a fraction of a_max (default 0.5).
        residual_penalty: a training-time price ``-residual_penalty * clip(u_rl)^2 * dt`` per control step
            (``info["reward_residual"]``; default 0), added to the Monitor-style episode return too (with a gate:
            on the correction applied, g clip(u_rl)).
        gate, gate_tolerance, gate_width, settle_time: the done-band gate (module docstring; default None: off).

    Observation: ``Box(-inf, inf, (n_inputs,))``; action ``Box(-1, 1, (1,))``, the correction u_rl.  Each info
    carries ``rival_action`` and ``residual_action``; ``info["terminal_observation"]`` the inputs of the
    episode's last observation (the rival run on it).  The step: :class:`ResidualVecEnvWrapper`.
    """

    owner = "RivalResidual"
    base_key = "rival_action"

    def __init__(self, venv, controller: str = DEFAULT_RIVAL, controller_kwargs: dict | None = None,
                 features=FEATURES, residual_scale: float = 0.5, residual_penalty: float = 0.0,
                 gate: str | None = None, gate_tolerance: float = 0.02, gate_width: float = 1.0,
                 settle_time: float = 1.0):
        if venv.action_space.shape != (1,):
            raise ValueError(f"RivalResidual corrects the trolley command only (action shape (1,)), got "
                             f"{venv.action_space.shape}")
        self.rival_inputs = RivalInputs(crane_env_of(venv), controller, controller_kwargs, features, gate=gate,
                                        gate_tolerance=gate_tolerance, gate_width=gate_width, settle_time=settle_time)
        super().__init__(venv, observation_space=spaces.Box(-np.inf, np.inf, shape=(self.rival_inputs.n_inputs,),
                                                            dtype=np.float32),
                         action_space=spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32))
        self._setup(residual_scale, residual_penalty, self.rival_inputs.control_dt, self.rival_inputs.n_inputs)

    def _new_state(self, n: int):
        return self.rival_inputs.new_state(n)

    def _base(self, obs, state, starts):
        return self.rival_inputs.inputs(obs, state, starts)

    def _applied_correction(self, u_rl):
        return self.rival_inputs.correction(self._inputs, u_rl)

    def _sent(self, state, actions):
        return self.rival_inputs.commit(state, actions)

    def _step_info(self, i: int, info: dict) -> None:
        if self.rival_inputs.gate is not None:
            info["residual_gate"] = float(self.rival_inputs.gate_values(self._inputs[i:i + 1])[0])


class RivalResidualPredictor:
    """Evaluation-time composition for a network trained under :class:`RivalResidual`: raw observations in,
    crane actions out, with SB3's ``predict(obs, state=None, episode_start=None, deterministic=True)`` on a
    batch.  The rival's state (and the command history) travel in the returned ``state`` (SB3's way: pass it
    back, ``state=None`` or ``episode_start`` at an episode's start); called the plain way, ``predict(obs)``
    with neither, the predictor keeps it itself and starts new episodes where the observation shows one
    (:class:`agents.control.episodes.EpisodeStarts`; :meth:`reset` between episodes it cannot tell apart).

    Args:
        network: ``network(inputs (n, n_inputs) float32, deterministic) -> u_rl (n,) or (n, 1)`` (the trained
            model behind its frozen observation normalisation).
        env: the crane env the rival is built for.
        controller, controller_kwargs, features, residual_scale, gate, gate_tolerance, gate_width, settle_time:
            as the RivalResidual it was trained under.
    """

    def __init__(self, network: Callable, env, controller: str = DEFAULT_RIVAL, controller_kwargs: dict | None = None,
                 features=FEATURES, residual_scale: float = 0.5, gate: str | None = None,
                 gate_tolerance: float = 0.02, gate_width: float = 1.0, settle_time: float = 1.0):
        self.network = network
        self.rival_inputs = RivalInputs(env, controller, controller_kwargs, features, gate=gate,
                                        gate_tolerance=gate_tolerance, gate_width=gate_width, settle_time=settle_time)
        self.residual_scale = _check_scale(residual_scale)
        rival = self.rival_inputs.rival
        self._episode_starts = EpisodeStarts(rival.max_speed, rival.control_dt, rival.beam_length,
                                             observed=rival.observed, config=self.rival_inputs.config)
        self._kept = None

    @classmethod
    def for_wrapper(cls, network: Callable, env, wrapper_kwargs: dict) -> RivalResidualPredictor:
        """The predictor of a network trained under ``RivalResidual(**wrapper_kwargs)`` (its recorded arguments;
        the training-time ``residual_penalty`` is left out)."""
        keep = ("controller", "controller_kwargs", "features", "residual_scale", "gate", "gate_tolerance",
                "gate_width", "settle_time")
        return cls(network, env, **{k: wrapper_kwargs[k] for k in keep if k in wrapper_kwargs})

    def reset(self) -> None:
        """Forget the state kept for plain ``predict(obs)`` calls."""
        self._kept = None
        self._episode_starts.reset()

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        ri = self.rival_inputs
        o = np.asarray(obs, dtype=np.float64)
        if o.shape[-1:] != (ri.n_obs,) or o.ndim not in (1, 2):
            raise ValueError(f"RivalResidualPredictor.predict: obs must have shape ({ri.n_obs},) or (n, {ri.n_obs}), "
                             f"got {o.shape}")
        single = o.ndim == 1
        o = o.reshape(-1, ri.n_obs)
        n = o.shape[0]
        plain = state is None and episode_start is None
        if plain:
            starts = self._episode_starts(o)
            st = self._kept if self._kept is not None and self._kept.shape[0] == n else ri.new_state(n)
        elif state is None:
            st, starts = ri.new_state(n), np.ones(n, dtype=bool)
        else:
            st = np.array(state, dtype=np.float64).reshape(n, ri.state_size)
            starts = np.zeros(n, dtype=bool)
            if episode_start is not None:
                starts = starts | np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (n,))
        u_rival, inputs, st = ri.inputs(o, st, starts)
        u_rl = np.asarray(self.network(inputs, deterministic), dtype=np.float64).reshape(n)
        action = compose(u_rival, ri.correction(inputs, u_rl), self.residual_scale).astype(np.float32).reshape(n, 1)
        st = ri.commit(st, action)
        if plain:
            self._kept = st
        return (action.reshape(1) if single else action), st.copy()
