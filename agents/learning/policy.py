"""Learned (Stable-Baselines3) policies as predictors on raw LadleCrane-v0 observations.

:func:`load_policy` returns a :class:`LearnedPolicy`, which answers the same call as every controller in
:mod:`agents`::

    policy = load_policy("ppo")                       # the policy shipped in agents/policies/ppo.zip
    policy = load_policy("runs/ppo_20250101-120000")  # a train.py run folder (its final model)
    policy = load_policy("runs/ppo_x/best_model.zip") # a model file (its normalisation is found beside it)
    action, _ = policy.predict(obs)                   # obs straight from gymnasium.make("LadleCrane-v0")
    sac = load_policy("sac").bind(field_env)          # the field crane's SAC (LadleCraneField-v0)
    ppo = load_policy("ppo").bind(field_env)          # "ppo" bound to a field env: the field PPO (VARIANTS)

The predictor applies the frozen observation statistics of the ``VecNormalize`` wrapper the model was trained
under (no updates, no reward normalisation), and first :func:`agents.learning.features.fine_features` if the
model was trained on them, so it takes raw observations.

A residual policy (trained under :class:`agents.learning.residual_policy.FeedforwardResidual`, like the shipped
"ppo") adds its network's output to a feed-forward plan made at the episode's start.  Both ways of calling
``predict`` deliver it:

* ``action, _ = policy.predict(obs)`` in a plain loop (no ``state``, no ``episode_start``): the policy keeps the
  plan itself, one row per observation of the batch, and starts a new plan where the observation shows a new
  episode (:class:`agents.control.episodes.EpisodeStarts`: the target error or the trolley jumps further
  than the trolley can travel in a control step, or the rope length changes), on the first call, and after
  :meth:`LearnedPolicy.reset`.  Call ``reset()`` between episodes that could look like one (the next starts
  where the last ended, toward the same target).
* SB3's way, ``action, state = policy.predict(obs, state, episode_start)`` (``evaluate_policy``): the plan
  travels in ``state``; pass back the state returned, and ``state=None`` or ``episode_start=True`` at an
  episode's start.  The policy's own plan is then neither used nor changed.

Both give the same actions.

Where a model's metadata (algorithm, env id and env settings, recipe, command) and normalisation statistics
come from, in order:

1. the ``ladlecrane.json`` entry inside the model zip (:mod:`agents.learning.policy_file`; the shipped policies
   and every ``train.py --export``): one self-describing file, nothing else is read;
2. beside a model file ``DIR/NAME.zip``: statistics in ``DIR/NAME_vecnormalize.pkl`` (train.py's best model and
   checkpoints), ``DIR/vecnormalize.pkl`` (train.py's final model) or ``DIR/NAME/vecnormalize.pkl`` (an rl-zoo3
   run folder) -- none found means raw observations; metadata in ``DIR/NAME.json``, else the ``config.yml`` of
   the run folder (train.py or rl-zoo3).

A model on other than the 9 raw observations with neither the entry nor companion files is refused with a
message naming the missing files.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from crane_env.envs.spec import OBS_SIZE, observed_names

from .features import fine_features
from .policy_file import ObservationNormalizer, read_entry
from .residual_policy import ResidualPredictor

__all__ = ["ALIASES", "DYNAMICS_KEYS", "SHIPPED", "VARIANTS", "LearnedPolicy", "load_policy", "policies_dir", "resolve_policy_files"]

#: Env arguments that change what an action or an observation means or the physics; evaluation must use the
#: same values as training.  Everything else in ``env_kwargs`` (reward weights, randomisation, tolerances,
#: time limit, termination) only shaped training.
DYNAMICS_KEYS = ("params", "rail_limits", "max_acceleration", "max_speed", "control_dt", "physics_dt",
                 "newton_tol", "newton_max_iter")


def policies_dir() -> Path:
    """The folder of the shipped policies (``agents/policies``, located through importlib.resources)."""
    from importlib.resources import files

    return Path(str(files("agents") / "policies"))


#: Names of the policies shipped in ``agents/policies/`` (one ``NAME.zip`` each), which ``load_policy`` takes
#: by name.  For the ideal crane (LadleCrane-v0's observation): "ppo" (a residual on the zv_fast feed-forward) and
#: "ppo_direct" (PPO commanding the acceleration directly); for the field crane (LadleCraneField-v0's): "ppo_field"
#: and "sac" (residuals on the zv_fast_lqg rival; docs/training.md).  "ppo" bound to a field env is "ppo_field"
#: (:data:`VARIANTS`).
SHIPPED = tuple(sorted(p.stem for p in policies_dir().glob("*.zip")))
#: Other names ``load_policy`` takes for a shipped policy: "sac_field" is "sac" (the one shipped SAC, a field policy).
ALIASES = {"sac_field": "sac"}
#: Shipped policies of one algorithm for other observation layouts, which a policy loaded by the name on the left
#: becomes when it is bound to an env that observes their layout (:meth:`LearnedPolicy.bind`): "ppo" is the ideal
#: crane's PPO (LadleCrane-v0's observation; unbound, or bound to such an env) and, bound to an env observing the
#: field crane's quantities, the field PPO "ppo_field".  (The two observe different quantities in the same 9
#: slots, so "ppo" could not simply be renamed without feeding one's observations to the other unbound.)
VARIANTS = {"ppo": ("ppo_field",)}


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
            try:
                data = yaml.safe_load(cfg.read_text()) or {}
            except yaml.YAMLError as exc:
                raise ValueError(f"{cfg}: corrupt run config ({exc})") from exc
            if isinstance(data, dict) and "algo" in data:
                return data
    zoo = _read_rl_zoo3_metadata(zip_path.parent / zip_path.stem)
    return zoo if zoo is not None else {}


def _ordered_pairs(loader, node):
    pairs = loader.construct_sequence(node.value[0], deep=True) if node.value else []
    return {k: v for k, v in pairs}


class _RlZoo3Loader(yaml.SafeLoader):
    """A safe YAML loader that also reads rl-zoo3's ``!!python/object/apply:collections.OrderedDict`` (as a dict)."""


_RlZoo3Loader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_pairs)


def _rl_zoo3_yaml(path: Path):
    """rl-zoo3's config.yml / args.yml: an OrderedDict of [key, value] pairs, read without arbitrary objects."""
    try:
        return yaml.load(path.read_text(), Loader=_RlZoo3Loader)  # noqa: S506 - a SafeLoader subclass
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


def _is_shipped_name(name_or_path) -> bool:
    """A bare name ("ppo"), not a path: no folder part, no .zip, no such file or folder here."""
    if not isinstance(name_or_path, str):
        return False
    path = Path(name_or_path)
    return (path.name == name_or_path and path.suffix != ".zip" and not path.exists()
            and not path.with_name(path.name + ".zip").exists())


def resolve_policy_files(name_or_path: str | Path) -> tuple[Path, Path | None]:
    """The model ``.zip`` and the ``VecNormalize`` ``.pkl`` beside it (or None) for a shipped name, a run folder
    or a model file.  Raises FileNotFoundError naming the file that is missing.  (A model zip with the
    ``ladlecrane.json`` entry carries its statistics: :func:`load_policy` then ignores any ``.pkl``.)"""
    if _is_shipped_name(name_or_path):
        name = ALIASES.get(name_or_path.lower(), name_or_path.lower())
        zip_path = policies_dir() / f"{name}.zip"
        if not zip_path.is_file():
            raise FileNotFoundError(
                f"no shipped policy {name!r}: {zip_path} does not exist (shipped: {', '.join(SHIPPED)}; train one "
                f"with `python train.py --algo ppo` and export it with `python train.py --export RUN "
                f"--export-name {name}`, or pass a run folder or model file to load_policy)")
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


def _load_vecnormalize(pkl: Path) -> ObservationNormalizer:
    """The observation statistics of a pickled ``VecNormalize`` (train.py runs, rl-zoo3 runs)."""
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        with open(pkl, "rb") as f:
            vn = pickle.load(f)  # noqa: S301 - a run's own file; load_policy's docstring says what this means
    except Exception as exc:  # noqa: BLE001 - any unpickling failure means a corrupt or foreign file
        raise ValueError(f"{pkl}: corrupt or unreadable VecNormalize statistics ({type(exc).__name__}: {exc})") \
            from exc
    if not isinstance(vn, VecNormalize):
        raise ValueError(f"{pkl}: expected pickled VecNormalize statistics, found a {type(vn).__name__}")
    return ObservationNormalizer.from_vecnormalize(vn)


def _algo_class(algo: str):
    import stable_baselines3 as sb3

    classes = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3, "a2c": sb3.A2C, "ddpg": sb3.DDPG}
    if algo not in classes:
        raise ValueError(f"load_policy: algo = {algo!r} must be one of {sorted(classes)}")
    return classes[algo]


class LearnedPolicy:
    """A trained SB3 model behind ``predict(obs, state, episode_start, deterministic)`` on raw observations
    (see the module docstring for the two ways of calling it).

    Attributes:
        algo: "ppo", "sac", ...
        path: the model file.
        normalizer: its frozen observation statistics (None if trained on raw observations).
        vecnormalize_path: the ``.pkl`` they were read from (None: from the model file's own entry, or none).
        env_id: the env id it was trained on (from its metadata; "LadleCrane-v0" if unknown).
        env_kwargs: every env argument of its training env (reward weights and randomisation included).
        dynamics_kwargs: the subset of ``env_kwargs`` that evaluation must reproduce (:data:`DYNAMICS_KEYS`).
        metadata: the whole metadata dict (command, seed, timesteps, versions, ...).
        model: the SB3 model.
        residual: the feed-forward composition of a residual policy (None: it commands the crane directly).
    """

    def __init__(self, model, algo: str, path: Path, normalizer: ObservationNormalizer | None = None,
                 vecnormalize_path: Path | None = None, metadata: dict[str, Any] | None = None):
        self.model = model
        self.algo = algo
        self.path = Path(path)
        self.normalizer = normalizer
        self.vecnormalize_path = vecnormalize_path
        self.metadata = dict(metadata or {})
        self.env_id = str(self.metadata.get("env_id") or self.metadata.get("env") or "LadleCrane-v0")
        self.env_kwargs = dict(self.metadata.get("env_kwargs") or {})
        self.dynamics_kwargs = {k: v for k, v in self.env_kwargs.items() if k in DYNAMICS_KEYS}
        self.observation_space = model.observation_space
        self.action_space = model.action_space
        self.residual_kwargs = _residual_kwargs(self.metadata)
        self.feature_kwargs = (None if self.residual_kwargs is not None
                               else _feature_kwargs(self.metadata, model.observation_space.shape))
        #: The RivalResidual arguments of a model trained on a classical rival (None: not one).
        self.rival_kwargs = _wrapper_kwargs(self.metadata, "vec_env_wrapper", "RivalResidual")
        #: The composition with the rival (:class:`agents.learning.rival_residual.RivalResidualPredictor`).
        self.rival = None
        #: The shipped name it was loaded by (None: a run folder or a file) and its :data:`VARIANTS`.
        self.shipped_name: str | None = None
        self.variants: tuple[str, ...] = ()
        self._variant_cache: dict[str, LearnedPolicy] = {}  # the family's policies as loaded
        if self.rival_kwargs is not None:
            self.bind(None)
        self.residual = None
        if self.residual_kwargs is not None:
            limits = {k: self.env_kwargs[k] for k in ("max_acceleration", "max_speed", "control_dt")
                      if k in self.env_kwargs}
            beam = _beam_length(self.env_kwargs.get("params"))
            if beam is not None:
                limits["beam_length"] = beam
            self.residual = ResidualPredictor.for_wrapper(self.residual_kwargs, **limits)

    def __repr__(self) -> str:
        return f"LearnedPolicy(algo={self.algo!r}, path='{self.path}', normalised={self.normalizer is not None})"

    @property
    def observed(self) -> tuple[str, ...]:
        """The quantities of the observation it was trained on, in observation order: its env arguments'
        ``observed`` over those registered for ``env_id`` (LadleCrane-v0's nine by default)."""
        kwargs = dict(self.env_kwargs)
        if "observed" not in kwargs:
            import gymnasium as gym

            import crane_env  # noqa: F401  (registers the env ids)

            try:
                kwargs = {**gym.spec(self.env_id).kwargs, **kwargs}
            except gym.error.Error:
                pass
        return observed_names(kwargs.get("observed"))

    def check_env(self, env) -> None:
        """ValueError unless ``env`` (a crane env, a wrapper of one, or a LadleCraneVectorEnv) observes what this
        policy was trained on, in the same order.  A plain ``predict(obs)`` cannot tell an observation of another
        layout with the same length; call this (or :meth:`bind`, which does) once for the env you run it on."""
        config = getattr(getattr(env, "unwrapped", env), "config", None)
        if config is None:
            raise ValueError(f"LearnedPolicy.check_env: {env!r} is not a crane env (no .config)")
        if tuple(config.observed) != self.observed:
            missing = [q for q in self.observed if q not in config.observed]
            raise ValueError(f"LearnedPolicy {self.path.name}: trained on observations {list(self.observed)}, the "
                             f"env observes {list(config.observed)}"
                             + (f" (it has no {', '.join(missing)})" if missing else ""))

    def variant_for(self, observed) -> LearnedPolicy | None:
        """The policy of this one's shipped family (:data:`VARIANTS`: itself included) that observes ``observed``
        (quantity names, or None for LadleCrane-v0's), loaded once and kept; None if none does."""
        layout = observed_names(observed)
        if layout == self.observed:
            return self
        for name in self.variants:  # the name it was loaded by first: its snapshot as loaded
            if name not in self._variant_cache:
                self._variant_cache[name] = load_policy(name)
            other = self._variant_cache[name]
            if other.observed == layout:
                return other
        return None

    def _become_variant_for(self, env) -> None:
        config = getattr(getattr(env, "unwrapped", env), "config", None)
        if config is None or not self.variants:
            return
        other = self.variant_for(config.observed)
        if other is None or other is self:
            return
        keep = ("shipped_name", "variants", "_variant_cache")
        self.__dict__.update({k: v for k, v in other.__dict__.items() if k not in keep})

    def _network(self, inputs, deterministic: bool = True):
        """The model's action for network inputs (the frozen statistics applied first)."""
        return self.model.predict(self.normalize_obs(inputs), deterministic=deterministic)[0]

    def bind(self, env) -> LearnedPolicy:
        """For a policy trained on a classical rival (RivalResidual): build the rival for ``env`` (a crane env or
        a LadleCraneVectorEnv with the configuration to be evaluated; None: the training env, ``env_id`` with
        ``env_kwargs``), and forget any kept state.  Any policy: ValueError if ``env`` does not observe what it was
        trained on (:meth:`check_env`).  Returns self (so ``factory = lambda env: policy.bind(env)``
        is a benchmark factory).  Other policies: nothing to do.

        A policy loaded by a shipped name with :data:`VARIANTS` ("ppo") first becomes the variant that observes
        what ``env`` observes, if its own layout is not that (the field PPO for LadleCraneField-v0; back to the
        ideal one for LadleCrane-v0)."""
        if env is not None:
            self._become_variant_for(env)
            self.check_env(env)
        if self.rival_kwargs is None:
            return self
        from .rival_residual import RivalResidualPredictor

        if env is None:
            import gymnasium as gym

            import crane_env  # noqa: F401  (registers the env ids)

            env = gym.make(self.env_id, **self.env_kwargs).unwrapped
        self.rival = RivalResidualPredictor.for_wrapper(self._network, env, self.rival_kwargs)
        return self

    def normalize_obs(self, obs) -> np.ndarray:
        """Raw observation(s) -> what the network was trained on: :func:`fine_features` if it was trained with
        them, then the frozen observation statistics.  For a residual policy the argument is already the
        network's 17 inputs (:func:`agents.learning.residual_policy.residual_inputs`: they need the plan's state)
        and only the statistics are applied."""
        obs = np.asarray(obs, dtype=np.float32)
        if self.residual is not None and obs.shape[-1:] != self.observation_space.shape:
            raise ValueError(f"LearnedPolicy.normalize_obs: a residual policy takes its {self.observation_space.shape} "
                             f"network inputs here (agents.learning.residual_policy.residual_inputs), got shape "
                             f"{obs.shape}")
        if self.feature_kwargs is not None:
            obs = fine_features(obs, **self.feature_kwargs)
        return obs if self.normalizer is None else self.normalizer(obs)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """Action(s) for raw observation(s) of shape (9,) or (n, 9); returns ``(action, state)``.

        A residual policy keeps its feed-forward plan: in ``state`` when the caller passes ``state`` or
        ``episode_start`` (SB3's way: pass back the state returned, ``episode_start`` or ``state=None`` at an
        episode's start), else itself, starting new plans where the observations show new episodes (module
        docstring); either way the returned state is the plan, (n, 3).  A policy on a classical rival
        (:meth:`bind`) keeps the rival's state the same two ways."""
        if self.rival is not None:
            return self.rival.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)
        if self.residual is None:
            return self.model.predict(self.normalize_obs(obs), state=state, episode_start=episode_start,
                                      deterministic=deterministic)
        o = np.asarray(obs, dtype=np.float64)
        if o.shape[-1:] != (OBS_SIZE,) or o.ndim not in (1, 2):
            raise ValueError(f"LearnedPolicy.predict: obs must have shape ({OBS_SIZE},) or (n, {OBS_SIZE}), "
                             f"got {o.shape}")
        u_ff, inputs, new_state = self.residual.inputs(o, state, episode_start)
        u_rl, _ = self.model.predict(self.normalize_obs(inputs), deterministic=deterministic)
        action = self.residual.action(u_ff, np.asarray(u_rl).reshape(-1)).astype(np.float32)
        return (action.reshape(1) if o.ndim == 1 else action.reshape(-1, 1)), new_state

    def reset(self) -> None:
        """Start new episodes: forget the plan kept for ``predict(obs)`` calls without ``state``."""
        if self.rival is not None:
            self.rival.reset()
        if self.residual is not None:
            self.residual.feedforward.reset()


def _snapshot(policy: LearnedPolicy) -> LearnedPolicy:
    """A LearnedPolicy object with ``policy``'s present attributes (what it was before becoming a variant)."""
    twin = LearnedPolicy.__new__(LearnedPolicy)
    twin.__dict__.update(policy.__dict__)
    return twin


def _beam_length(params) -> float | None:
    """The beam length of the env's ``params`` setting (a CraneParams or a dict of its fields), if it sets one."""
    value = params.get("beam_length") if isinstance(params, dict) else getattr(params, "beam_length", None)
    return None if value is None else float(value)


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
    """The FeedforwardResidual arguments a model was trained with (None: it commands the crane directly); also
    a VecFeedforwardResidual named directly under vec_env_wrapper."""
    found = _wrapper_kwargs(metadata, "env_wrapper", "FeedforwardResidual")
    return found if found is not None else _wrapper_kwargs(metadata, "vec_env_wrapper", "VecFeedforwardResidual")


def _feature_kwargs(metadata: dict, obs_shape) -> dict | None:
    """The FineFeatures arguments a model was trained with (from its recorded vec_env_wrapper list), {} for a
    13-entry model without that record, None for a model on the raw 9 observations."""
    found = _wrapper_kwargs(metadata, "vec_env_wrapper", "FineFeatures")
    if found is not None:
        return found
    if tuple(obs_shape) == (13,):
        return {}
    return None


def _expects_normalization(metadata: dict) -> bool:
    """Whether the recorded recipe trained under VecNormalize."""
    norm = (metadata.get("hyperparams") or {}).get("normalize", False)
    return norm not in (False, None, "False", "false")


def load_policy(name_or_path: str | Path, *, algo: str | None = None, device: str = "cpu") -> LearnedPolicy:
    """Load a learned policy as a predictor on raw observations (module docstring: ``predict``'s two ways).

    Args:
        name_or_path: a shipped name (:data:`SHIPPED`: "ppo", "ppo_direct", "ppo_field", "sac", the files
            ``agents/policies/NAME.zip``; or one of :data:`ALIASES`, "sac_field"),
            a train.py run folder (its ``model.zip``), an rl-zoo3 run folder, or a model ``.zip``.
        algo: the algorithm, if neither the metadata nor the model file tells it.
        device: torch device for the network ("cpu" is the right choice for these small MLPs).

    Security: load only model files you trust.  An SB3 model file holds pickled Python objects (in its ``data``
    entry: the policy's schedules, spaces, ...), and a ``vecnormalize.pkl`` is a pickle: loading a file from
    an untrusted source can run arbitrary code.  (The shipped policies carry their normalisation as plain
    arrays: loading them unpickles nothing of this project's.)

    Raises:
        FileNotFoundError: the model file is missing (the message names it).
        ValueError: the model file, its metadata or its normalisation statistics are corrupt, or missing for a
            model that needs them (the message names the files).
    """
    zip_path, pkl = resolve_policy_files(name_or_path)
    embedded = read_entry(zip_path)
    if embedded is not None:
        (metadata, normalizer), pkl = embedded, None
    else:
        metadata = _read_metadata(zip_path)
        normalizer = _load_vecnormalize(pkl) if pkl is not None else None
    algo = (algo or metadata.get("algo") or _algo_from_zip(zip_path)).lower()
    cls = _algo_class(algo)
    # Schedules are not needed for prediction; replacing them avoids unpickling closures across versions.
    custom = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0}
    try:
        model = cls.load(zip_path, device=device, custom_objects=custom)
    except FileNotFoundError:
        raise
    except Exception as exc:  # noqa: BLE001 - SB3 raises many kinds on a damaged file
        raise ValueError(f"{zip_path}: corrupt or unreadable {algo.upper()} model file "
                         f"({type(exc).__name__}: {exc})") from exc
    shape = tuple(model.observation_space.shape)
    if normalizer is None and embedded is None and (not metadata and shape != (OBS_SIZE,)
                                                    or _expects_normalization(metadata)):
        d, stem = zip_path.parent, zip_path.stem
        raise ValueError(
            f"{zip_path}: a model on {shape} network inputs, but its companion files are missing: its "
            f"normalisation statistics ({d / (stem + '_vecnormalize.pkl')} or {d / 'vecnormalize.pkl'}) and "
            f"its recipe ({d / 'config.yml'} of its run folder, or {zip_path.with_suffix('.json')}); copy them "
            f"with the model, or make one self-describing file with `python train.py --export RUN`")
    if normalizer is not None and normalizer.shape != shape:
        # (FineFeatures' models: both 13 entries)
        raise ValueError(f"{pkl or zip_path}: normalisation statistics of shape {normalizer.shape} do not match "
                         f"the model's observations {shape} ({zip_path})")
    policy = LearnedPolicy(model, algo, zip_path, normalizer, pkl, metadata)
    name = str(name_or_path).lower() if _is_shipped_name(name_or_path) else None
    if name in VARIANTS:
        policy.shipped_name = name
        policy.variants = (name, *VARIANTS[name])
        policy._variant_cache[name] = _snapshot(policy)
    return policy
