"""Learned (Stable-Baselines3) policies as predictors on raw LadleCrane-v0 observations.

:func:`load_policy` returns a :class:`LearnedPolicy`, which answers the same call as every controller in
:mod:`agents`::

    policy = load_policy("ppo")                       # the policy shipped in agents/policies/
    policy = load_policy("runs/ppo_20250101-120000")  # a train.py run folder (its final model)
    policy = load_policy("runs/ppo_x/best_model.zip") # a model file (its normalisation is found beside it)
    action, state = policy.predict(obs, state, episode_start)  # obs straight from gymnasium.make("LadleCrane-v0")

A residual policy (trained under :class:`agents.learning.residual_policy.FeedforwardResidual`, like the shipped "ppo") adds its
network's output to a feed-forward plan that travels in ``state``: pass the returned state back, and
``state=None`` or ``episode_start=True`` at an episode's start.

The predictor applies the observation statistics of the ``VecNormalize`` wrapper the model was trained under
(read from the saved ``.pkl``, frozen: no updates, no reward normalisation), and first :func:`fine_features` if
the model was trained on them, so it takes raw observations.

Where the normalisation statistics of a model file ``DIR/NAME.zip`` are looked for, in order:
``DIR/NAME_vecnormalize.pkl`` (train.py's best model and checkpoints, the shipped ``ppo_vecnormalize.pkl``),
``DIR/vecnormalize.pkl`` (train.py's final model), ``DIR/NAME/vecnormalize.pkl`` (an rl-zoo3 run folder).
None found means the model was trained on raw observations.  The metadata (algorithm, env id and env
settings, command) come from ``DIR/NAME.json`` (shipped policies) or ``DIR/config.yml`` (train.py runs).

This module also holds the wrappers of the shipped recipe (``agents/hyperparams/ppo.yml``): ``SettleShaping``
(reward shaping) and ``FineFeatures`` (observation features, :func:`fine_features`; the predictor applies them
to raw observations), both VecEnv wrappers, and :class:`TargetMix` (episode mix); see ``docs/training.md``.

torch and Stable-Baselines3 are imported only when a policy is loaded.
"""

from __future__ import annotations

import json
import math
import pickle
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

# FineFeatures and SettleShaping (VecEnv wrappers) are module attributes built on first access (see __getattr__).
__all__ = ["SHIPPED", "LearnedPolicy", "TargetMix", "fine_features", "load_policy", "policies_dir",
           "resolve_policy_files"]

#: Names of the policies that ``load_policy`` looks for in ``agents/policies/``: "ppo" (the shipped PPO, a
#: residual on the zv_fast feed-forward), "sac", and "ppo_direct" (PPO commanding the acceleration directly).
SHIPPED = ("ppo", "sac", "ppo_direct")

#: Env arguments that change what an action or an observation means or the physics; evaluation must use the
#: same values as training.  Everything else in ``env_kwargs`` (reward weights, randomisation, tolerances,
#: time limit, termination) only shaped training.
DYNAMICS_KEYS = ("params", "rail_limits", "max_acceleration", "max_speed", "control_dt", "physics_dt",
                 "newton_tol", "newton_max_iter")


def policies_dir() -> Path:
    """The folder of the shipped policies (``agents/policies``, located through importlib.resources)."""
    try:
        from importlib.resources import files

        return Path(str(files("agents") / "policies"))
    except (ModuleNotFoundError, TypeError):  # pragma: no cover - namespace or zipped installs
        return Path(__file__).resolve().parent / "policies"


def _algo_from_zip(zip_path: Path) -> str:
    """Guess the algorithm of an SB3 model file from the policy class recorded in its ``data`` entry."""
    try:
        with zipfile.ZipFile(zip_path) as zf:
            data = json.loads(zf.read("data").decode("utf-8"))
    except (zipfile.BadZipFile, KeyError, ValueError, OSError) as exc:
        raise ValueError(f"{zip_path}: not a readable Stable-Baselines3 model file ({exc})") from exc
    module = str(data.get("policy_class", {}).get("__module__", ""))
    for algo in ("sac", "td3", "ddpg", "dqn"):
        if f".{algo}." in module:
            return algo
    return "ppo"


def _read_metadata(zip_path: Path) -> dict[str, Any]:
    """Metadata of a model: ``NAME.json`` beside it, else the run's ``config.yml`` (train.py or rl-zoo3)."""
    side = zip_path.with_suffix(".json")
    if side.is_file():
        try:
            return json.loads(side.read_text())
        except ValueError as exc:
            raise ValueError(f"{side}: corrupt policy metadata ({exc})") from exc
    for folder in (zip_path.parent, zip_path.parent.parent):
        cfg = folder / "config.yml"
        if cfg.is_file():
            import yaml

            try:
                data = yaml.safe_load(cfg.read_text()) or {}
            except yaml.YAMLError as exc:
                raise ValueError(f"{cfg}: corrupt run config ({exc})") from exc
            if isinstance(data, dict) and "algo" in data:
                return data
    zoo = _read_rl_zoo3_metadata(zip_path.parent / zip_path.stem)
    return zoo if zoo is not None else {}


def _rl_zoo3_yaml(path: Path):
    """rl-zoo3's config.yml / args.yml: an OrderedDict of [key, value] pairs, read without arbitrary objects."""
    import yaml

    class _Loader(yaml.SafeLoader):
        pass

    def _ordered(loader, node):
        pairs = loader.construct_sequence(node.value[0], deep=True) if node.value else []
        return {k: v for k, v in pairs}

    _Loader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered)
    try:
        return yaml.load(path.read_text(), Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: corrupt rl-zoo3 run config ({exc})") from exc


def _read_rl_zoo3_metadata(folder: Path) -> dict[str, Any] | None:
    """Metadata of an rl-zoo3 run (``<run>/<env_id>/config.yml`` and ``args.yml`` beside ``<run>/<env_id>.zip``):
    the hyperparameters (with their wrappers), env_kwargs, algo and env id; None if it is not one."""
    cfg = folder / "config.yml"
    if not cfg.is_file():
        return None
    hp = _rl_zoo3_yaml(cfg)
    if not isinstance(hp, dict):
        return None
    args = _rl_zoo3_yaml(folder / "args.yml") if (folder / "args.yml").is_file() else {}
    args = args if isinstance(args, dict) else {}
    env_kwargs = dict(hp.get("env_kwargs") or {})
    env_kwargs.update(args.get("env_kwargs") or {})
    return {"algo": args.get("algo"), "env_id": args.get("env") or folder.name, "env_kwargs": env_kwargs,
            "hyperparams": hp, "command": "rl_zoo3.train", "source": "rl-zoo3"}


def resolve_policy_files(name_or_path: str | Path) -> tuple[Path, Path | None]:
    """The model ``.zip`` and its ``VecNormalize`` ``.pkl`` (or None) for a shipped name, a run folder or a
    model file.  Raises FileNotFoundError naming the file that is missing."""
    if isinstance(name_or_path, str) and name_or_path.lower() in SHIPPED and not Path(name_or_path).exists():
        name = name_or_path.lower()
        zip_path = policies_dir() / f"{name}.zip"
        if not zip_path.is_file():
            raise FileNotFoundError(
                f"no shipped {name.upper()} policy: {zip_path} does not exist (train one with "
                f"`python train.py --algo {name}` and export it with `python train.py --export RUN --export-name "
                f"{name}`, or pass a run folder or model file to load_policy)")
        pkl = zip_path.with_name(f"{name}_vecnormalize.pkl")
        return zip_path, pkl if pkl.is_file() else None

    path = Path(name_or_path).expanduser()
    if path.is_dir():
        candidates = [path / "model.zip"]
        # rl-zoo3 run folder: <env_id>.zip beside a <env_id>/ folder holding vecnormalize.pkl
        candidates += sorted(p for p in path.glob("*.zip") if (path / p.stem).is_dir())
        candidates += [path / "best_model.zip"]
        zip_path = next((c for c in candidates if c.is_file()), None)
        if zip_path is None:
            raise FileNotFoundError(f"{path / 'model.zip'}: no model file in run folder {path}")
    else:
        zip_path = path if path.suffix == ".zip" else path.with_name(path.name + ".zip")
        if not zip_path.is_file():
            raise FileNotFoundError(f"{zip_path}: model file not found")
    d, stem = zip_path.parent, zip_path.stem
    for pkl in (d / f"{stem}_vecnormalize.pkl", d / "vecnormalize.pkl", d / stem / "vecnormalize.pkl"):
        if pkl.is_file():
            return zip_path, pkl
    return zip_path, None


def _load_vecnormalize(pkl: Path):
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        with open(pkl, "rb") as f:
            vn = pickle.load(f)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure means a corrupt or foreign file
        raise ValueError(f"{pkl}: corrupt or unreadable VecNormalize statistics ({type(exc).__name__}: {exc})") \
            from exc
    if not isinstance(vn, VecNormalize):
        raise ValueError(f"{pkl}: expected pickled VecNormalize statistics, found a {type(vn).__name__}")
    return vn


def _algo_class(algo: str):
    import stable_baselines3 as sb3

    classes = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3, "a2c": sb3.A2C, "ddpg": sb3.DDPG}
    if algo not in classes:
        raise ValueError(f"load_policy: algo = {algo!r} must be one of {sorted(classes)}")
    return classes[algo]


class LearnedPolicy:
    """A trained SB3 model behind ``predict(obs, state, episode_start, deterministic)`` on raw observations.

    Attributes:
        algo: "ppo", "sac", ...
        path: the model file.
        vecnormalize_path: its normalisation statistics (None if trained on raw observations).
        env_id: the env id it was trained on (from its metadata; "LadleCrane-v0" if unknown).
        env_kwargs: every env argument of its training env (reward weights and randomisation included).
        dynamics_kwargs: the subset of ``env_kwargs`` that evaluation must reproduce (:data:`DYNAMICS_KEYS`).
        metadata: the whole metadata dict (command, seed, timesteps, versions, ...).
        model: the SB3 model.
    """

    def __init__(self, model, algo: str, path: Path, vecnormalize=None, vecnormalize_path: Path | None = None,
                 metadata: dict[str, Any] | None = None):
        self.model = model
        self.algo = algo
        self.path = Path(path)
        self.vecnormalize_path = vecnormalize_path
        self._vn = vecnormalize
        self.metadata = dict(metadata or {})
        self.env_id = str(self.metadata.get("env_id") or self.metadata.get("env") or "LadleCrane-v0")
        self.env_kwargs = dict(self.metadata.get("env_kwargs") or {})
        self.dynamics_kwargs = {k: v for k, v in self.env_kwargs.items() if k in DYNAMICS_KEYS}
        self.observation_space = model.observation_space
        self.action_space = model.action_space
        self.residual_kwargs = _residual_kwargs(self.metadata)
        self.feature_kwargs = (None if self.residual_kwargs is not None
                               else _feature_kwargs(self.metadata, model.observation_space.shape))
        self.residual = None
        if self.residual_kwargs is not None:
            from .residual_policy import ResidualPredictor

            limits = {k: self.env_kwargs[k] for k in ("max_acceleration", "max_speed", "control_dt")
                      if k in self.env_kwargs}
            self.residual = ResidualPredictor(**self.residual_kwargs, **limits)

    def __repr__(self) -> str:
        return f"LearnedPolicy(algo={self.algo!r}, path='{self.path}', normalised={self._vn is not None})"

    def normalize_obs(self, obs) -> np.ndarray:
        """Raw observation(s) -> what the network was trained on: :func:`fine_features` if it was trained with
        them, then the frozen VecNormalize statistics.  For a residual policy the argument is already the
        network's 17 inputs (:func:`agents.learning.residual_policy.residual_inputs`: they need the plan's state) and only the
        statistics are applied."""
        obs = np.asarray(obs, dtype=np.float32)
        if self.residual is not None and obs.shape[-1:] != self.observation_space.shape:
            raise ValueError(f"LearnedPolicy.normalize_obs: a residual policy takes its {self.observation_space.shape} "
                             f"network inputs here (agents.learning.residual_policy.residual_inputs), got shape {obs.shape}")
        if self.feature_kwargs is not None:
            obs = fine_features(obs, **self.feature_kwargs)
        if self._vn is None or not self._vn.norm_obs:
            return obs
        return self._vn.normalize_obs(obs)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """Action(s) for raw observation(s) of shape (9,) or (n, 9); returns ``(action, state)``.

        A residual policy (trained under :class:`agents.learning.residual_policy.FeedforwardResidual`) keeps its feed-forward
        plan in ``state``: pass back the state it returned, and ``episode_start`` (or ``state=None``) at the
        start of an episode, as SB3's ``evaluate_policy`` does."""
        if self.residual is None:
            return self.model.predict(self.normalize_obs(obs), state=state, episode_start=episode_start,
                                      deterministic=deterministic)
        o = np.asarray(obs, dtype=np.float64)
        if o.shape[-1:] != (9,) or o.ndim not in (1, 2):
            raise ValueError(f"LearnedPolicy.predict: obs must have shape (9,) or (n, 9), got {o.shape}")
        u_ff, inputs, new_state = self.residual.inputs(o, state, episode_start)
        u_rl, _ = self.model.predict(self.normalize_obs(inputs), deterministic=deterministic)
        action = self.residual.action(u_ff, np.asarray(u_rl).reshape(-1)).astype(np.float32)
        return (action.reshape(1) if o.ndim == 1 else action.reshape(-1, 1)), new_state

    def reset(self) -> None:
        """Nothing to reset: any per-episode state travels in predict's ``state`` (present so evaluation
        loops can call it on every controller)."""


def _wrapper_kwargs(metadata: dict, key: str, suffix: str) -> dict | None:
    """The arguments of the wrapper whose name ends with ``suffix`` in the recorded ``hyperparams[key]``
    list (None if it is not there)."""
    wrappers = (metadata.get("hyperparams") or {}).get(key) or []
    for item in wrappers if isinstance(wrappers, list) else [wrappers]:
        name, kwargs = (item, {}) if isinstance(item, str) else next(iter(item.items()))
        if str(name).endswith(suffix):
            return dict(kwargs or {})
    return None


def _residual_kwargs(metadata: dict) -> dict | None:
    """The FeedforwardResidual arguments a model was trained with (None: it commands the crane directly)."""
    return _wrapper_kwargs(metadata, "env_wrapper", "FeedforwardResidual")


def _feature_kwargs(metadata: dict, obs_shape) -> dict | None:
    """The FineFeatures arguments a model was trained with (from its recorded vec_env_wrapper list), {} for a
    13-entry model without that record, None for a model on the raw 9 observations."""
    found = _wrapper_kwargs(metadata, "vec_env_wrapper", "FineFeatures")
    if found is not None:
        return found
    if tuple(obs_shape) == (13,):
        return {}
    return None


def load_policy(name_or_path: str | Path, *, algo: str | None = None, device: str = "cpu") -> LearnedPolicy:
    """Load a learned policy as a predictor on raw observations.

    Args:
        name_or_path: "ppo" or "sac" (the policies shipped in ``agents/policies/``), a train.py run folder
            (its ``model.zip``), an rl-zoo3 run folder, or a model ``.zip``.
        algo: the algorithm, if neither the metadata nor the model file tells it.
        device: torch device for the network ("cpu" is the right choice for these small MLPs).

    Raises:
        FileNotFoundError: the model file is missing (the message names it).
        ValueError: the model file or its normalisation statistics are corrupt (the message names the file).
    """
    zip_path, pkl = resolve_policy_files(name_or_path)
    metadata = _read_metadata(zip_path)
    algo = (algo or metadata.get("algo") or _algo_from_zip(zip_path)).lower()
    cls = _algo_class(algo)
    vn = _load_vecnormalize(pkl) if pkl is not None else None
    # Schedules are not needed for prediction; replacing them avoids unpickling closures across versions.
    custom = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0}
    try:
        model = cls.load(zip_path, device=device, custom_objects=custom)
    except FileNotFoundError:
        raise
    except Exception as exc:  # noqa: BLE001 - SB3 raises many kinds on a damaged file
        raise ValueError(f"{zip_path}: corrupt or unreadable {algo.upper()} model file "
                         f"({type(exc).__name__}: {exc})") from exc
    if vn is not None and vn.observation_space.shape != model.observation_space.shape:
        # (FineFeatures' models: both 13 entries)
        raise ValueError(f"{pkl}: normalisation statistics of shape {vn.observation_space.shape} do not match "
                         f"the model's observations {model.observation_space.shape} ({zip_path})")
    return LearnedPolicy(model, algo, zip_path, vn, pkl, metadata)


# ---------------------------------------------------------------------------------------------------------------
class TargetMix(gym.Wrapper):
    """Training-time episode mix: with probability ``p_rail_end`` an episode's target is the far rail end.

    Under ``target_range`` randomisation a target exactly at the rail end never occurs, yet the paper's
    nominal move ends there (26.25 m), where the env's end-limit brake acts and the trolley cannot move
    further to catch a swing.  The other randomised draws (rope, payload, initial swing) are kept.  Its
    random stream is seeded from the first ``reset(seed=...)``.  An env wrapper (``env_wrapper`` in the
    hyperparameter file, rl-zoo3 too); the batched vector env cannot take it.
    """

    def __init__(self, env: gym.Env, p_rail_end: float = 0.25):
        super().__init__(env)
        if not (0.0 <= p_rail_end <= 1.0):
            raise ValueError(f"TargetMix.p_rail_end = {p_rail_end!r} must be in [0, 1]")
        self.p_rail_end = float(p_rail_end)
        self._rng = np.random.default_rng()

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._rng = np.random.default_rng([int(seed), 0x7A16])
        if self._rng.random() < self.p_rail_end:
            options = dict(options or {})
            options.setdefault("target", float(self.env.unwrapped.rail_limits[1]))
        return self.env.reset(seed=seed, options=options)


def _vec_env_wrapper_base():
    from stable_baselines3.common.vec_env import VecEnvWrapper

    return VecEnvWrapper


def fine_features(obs, position_scale: float = 0.25, speed_scale: float = 0.1, offset_scale: float = 0.02,
                  offset_rate_scale: float = 0.02) -> np.ndarray:
    """Raw LadleCrane observations (..., 9) -> (..., 13): the 9 raw entries and 4 features that resolve the
    last centimetres, each tanh(quantity / scale):

    | feature | quantity | default scale |
    |---|---|---|
    | 9  | target error e = 10 obs[0] [m] | 0.25 m |
    | 10 | trolley speed as a fraction of v_max, obs[2] | 0.1 |
    | 11 | payload offset from the trolley l_p theta = obs[8] obs[3] [m] | 0.02 m |
    | 12 | its rate l_p theta' = obs[8] obs[4] [m/s] | 0.02 m/s |

    After VecNormalize, a 2 cm target error is about 0.002 of the raw target-error input's spread (it must
    cover 24 m); these features make it order 0.1, so a small network can act on it."""
    obs = np.asarray(obs, dtype=np.float32)
    extra = np.stack([np.tanh(10.0 * obs[..., 0] / position_scale), np.tanh(obs[..., 2] / speed_scale),
                      np.tanh(obs[..., 8] * obs[..., 3] / offset_scale),
                      np.tanh(obs[..., 8] * obs[..., 4] / offset_rate_scale)], axis=-1).astype(np.float32)
    return np.concatenate([obs, extra], axis=-1)


def __getattr__(name):
    # The VecEnv wrappers subclass SB3's VecEnvWrapper; they are built on first access so that importing this
    # module does not import torch.
    if name == "SettleShaping":
        return _settle_shaping_class()
    if name == "FineFeatures":
        return _fine_features_class()
    raise AttributeError(f"module 'agents.learning.policy' has no attribute {name!r}")


_FINE = None


def _fine_features_class():
    global _FINE
    if _FINE is not None:
        return _FINE
    from gymnasium import spaces

    VecEnvWrapper = _vec_env_wrapper_base()

    class FineFeatures(VecEnvWrapper):
        """Observation features for precision (a VecEnv wrapper): appends :func:`fine_features`' four
        entries to the 9 raw ones (also to ``info["terminal_observation"]``).  ``load_policy`` applies the
        same function to raw observations, so a policy trained with it still takes raw observations."""

        def __init__(self, venv, position_scale: float = 0.25, speed_scale: float = 0.1, offset_scale: float = 0.02,
                     offset_rate_scale: float = 0.02):
            self.scales = dict(position_scale=float(position_scale), speed_scale=float(speed_scale),
                               offset_scale=float(offset_scale), offset_rate_scale=float(offset_rate_scale))
            for name, value in self.scales.items():
                if not (math.isfinite(value) and value > 0):
                    raise ValueError(f"FineFeatures.{name} = {value!r} must be a finite number > 0")
            if venv.observation_space.shape != (9,):
                raise ValueError(f"FineFeatures needs LadleCrane's 9 raw observations, got shape "
                                 f"{venv.observation_space.shape}")
            low = np.concatenate([venv.observation_space.low, -np.ones(4, np.float32)])
            high = np.concatenate([venv.observation_space.high, np.ones(4, np.float32)])
            super().__init__(venv, observation_space=spaces.Box(low, high, dtype=np.float32))

        def reset(self):
            return fine_features(self.venv.reset(), **self.scales)

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            for info in infos:
                if "terminal_observation" in info:
                    info["terminal_observation"] = fine_features(info["terminal_observation"], **self.scales)
            return fine_features(obs, **self.scales), rewards, dones, infos

    _FINE = FineFeatures
    return FineFeatures


_SETTLE = None


def _settle_shaping_class():
    global _SETTLE
    if _SETTLE is not None:
        return _SETTLE
    VecEnvWrapper = _vec_env_wrapper_base()

    class SettleShaping(VecEnvWrapper):
        """Training-time reward shaping (a VecEnv wrapper): a price on distance to the target and on any
        swing, down to millimetres.  Per control step of length dt it adds

            - dt * [ arrive_weight * (|e| / distance_scale + 1 - exp(-|e| / position_scale))
                     + swing_weight * 2 (sqrt(1 + A / swing_scale) - 1) ]  +  dt * settle_bonus * [settled]

        with e the trolley's distance to the target [m] and A = l_p sqrt((theta - theta_a)^2 + (theta' / omega)^2)
        the amplitude of the payload's free swing [m]: its oscillation about the angle theta_a = -atan(a / g) at
        which it would hang still under the trolley's current acceleration a (omega = sqrt(g / l_p)).  Once the
        trolley stops, theta_a = 0 and A is the whole swing; during a constant acceleration the steady tilt is
        not charged, only the oscillation on top of it, so a hard but clean (input-shaped) deceleration costs
        nothing and a jerky one costs what it leaves swinging.

        * The first term is a price on distance, paid every second: linear over the whole rail (so that every
          state tells which way is better, and a policy that stays put, say pushing against the rail end where
          nothing swings, pays most), plus a step of ``arrive_weight`` per second that falls to zero over the
          last few ``position_scale`` (a sharp price on a centimetre position error).  Together they give the
          time pressure that the env's ``time`` term gives only when episodes end on delivery.  The env's
          ``progress`` term is a potential difference: it says which way to go but pays a slow move as much as
          a fast one; its ``final_error`` is paid on the last step only, which a policy that does not see the
          time cannot anticipate (the recipe sets ``final_error_weight`` to 0).
        * The second prices swing: about ``swing_weight * A / swing_scale`` per second for swings below
          ``swing_scale`` (2 mm of payload travel), growing as sqrt(A) above.  Its slope at zero keeps paying
          for the last millimetres of a residual swing, where the env's own quadratic swing term
          (``swing_weight * int theta^2 dt``) is worth next to nothing; growing without bound, it also keeps
          large swings during the transfer expensive (a log price, tried first, made a 6-degree swing at cruise
          almost as cheap as a 1-degree one).  It applies everywhere: a price that applied only near the target
          taught the policy to keep away from a target it could not yet reach calmly.
        * The third pays ``settle_bonus`` per second while the crane is settled at the target: trolley within
          ``settle_tolerance`` (0.02 m) of it and slower than ``settle_tolerance`` per second, payload within
          ``settle_tolerance`` of the trolley horizontally and slower than that relative to it (the env's
          delivery test, every step rather than once).  Without it the policies crept up on the target: the
          dense prices alone make a slow exponential approach nearly as good as a quick stop.

        * ``swing_speed_scale`` (default None: the swing is priced at every speed) limits the swing price to a
          trolley at (or near) rest: it is multiplied by exp(-|v| / swing_speed_scale).  For a residual policy
          on a time-optimal feed-forward (:mod:`agents.learning.residual_policy`), whose bang-coast-bang ramps swing the payload
          freely between their pulses on purpose, a price at every speed makes a slower, gentler move as good
          as the fast one; a stopped trolley still pays for what the evaluation measures, the swing left after
          the stop, wherever it stops (a price gated on the distance to the target instead taught the policy to
          stop short of the target, where its swing was free).

        Everything is read from ``info`` (dt from ``info["time"]``), so it wraps any LadleCrane VecEnv (Dummy,
        Subproc, batched with full infos) and works in rl-zoo3 as ``vec_env_wrapper``.  The term is reported as
        ``info["reward_settle"]`` and added to the Monitor's episode return (``info["episode"]["r"]``), so that
        ``ep_rew_mean`` and the evaluation that keeps the best model see the reward that is optimised.  The
        dynamics are untouched.
        """

        def __init__(self, venv, arrive_weight: float = 1.0, swing_weight: float = 0.1,
                     distance_scale: float = 2.0, position_scale: float = 0.2, swing_scale: float = 0.002,
                     settle_bonus: float = 2.0, settle_tolerance: float = 0.02, gravity: float = 9.81,
                     swing_speed_scale: float | None = None):
            super().__init__(venv)
            if swing_speed_scale is not None and not (math.isfinite(swing_speed_scale) and swing_speed_scale > 0):
                raise ValueError(f"SettleShaping.swing_speed_scale = {swing_speed_scale!r} must be a finite number "
                                 "> 0 [m/s] or None")
            self.swing_speed_scale = None if swing_speed_scale is None else float(swing_speed_scale)
            for name, value in (("arrive_weight", arrive_weight), ("swing_weight", swing_weight),
                                ("settle_bonus", settle_bonus)):
                if not (math.isfinite(value) and value >= 0):
                    raise ValueError(f"SettleShaping.{name} = {value!r} must be a finite number >= 0")
            for name, value in (("distance_scale", distance_scale), ("position_scale", position_scale),
                                ("swing_scale", swing_scale), ("settle_tolerance", settle_tolerance),
                                ("gravity", gravity)):
                if not (math.isfinite(value) and value > 0):
                    raise ValueError(f"SettleShaping.{name} = {value!r} must be a finite number > 0")
            self.arrive_weight = float(arrive_weight)
            self.swing_weight = float(swing_weight)
            self.distance_scale = float(distance_scale)
            self.position_scale = float(position_scale)
            self.swing_scale = float(swing_scale)
            self.settle_bonus = float(settle_bonus)
            self.settle_tolerance = float(settle_tolerance)
            self.gravity = float(gravity)
            self._prev_time = np.zeros(self.num_envs)
            self._episode_sum = np.zeros(self.num_envs)

        def shaping(self, info: dict, dt: float) -> float:
            """The shaping term for one step that ended in the state described by ``info``."""
            lp = info["rope_length"]
            th, thd = info["swing_angle"], info["swing_rate"]
            th_a = -math.atan(info["trolley_acceleration"] / self.gravity)
            amp = lp * math.hypot(th - th_a, thd * math.sqrt(lp / self.gravity))
            err = abs(info["target"] - info["trolley_position"])
            tol = self.settle_tolerance
            settled = (err <= tol and abs(info["trolley_velocity"]) <= tol and abs(lp * math.sin(th)) <= tol
                       and abs(lp * thd * math.cos(th)) <= tol)
            gate = (1.0 if self.swing_speed_scale is None
                    else math.exp(-abs(info["trolley_velocity"]) / self.swing_speed_scale))
            return dt * (self.settle_bonus * settled
                         - self.arrive_weight * (err / self.distance_scale + 1.0 - math.exp(-err / self.position_scale))
                         - gate * self.swing_weight * 2.0 * (math.sqrt(1.0 + amp / self.swing_scale) - 1.0))

        def reset(self):
            self._prev_time[:] = 0.0
            self._episode_sum[:] = 0.0
            return self.venv.reset()

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            rewards = np.array(rewards, dtype=np.float64)
            for i, info in enumerate(infos):
                t = info["time"]
                term = self.shaping(info, t - self._prev_time[i])
                info["reward_settle"] = term
                rewards[i] += term
                self._episode_sum[i] += term
                self._prev_time[i] = t
                if dones[i]:
                    # Monitor (inside) recorded the env's return; report the return that is optimised.
                    if "episode" in info:
                        info["episode"] = dict(info["episode"], r=info["episode"]["r"] + self._episode_sum[i])
                    self._prev_time[i] = 0.0
                    self._episode_sum[i] = 0.0
            return obs, rewards.astype(np.float32), dones, infos

    _SETTLE = SettleShaping
    return SettleShaping
