"""Who runs in an evaluation: the classical baselines and learned policies, each with the env settings it needs.

An :class:`Entry` is one controller of the ranking.  Learned policies come through a ``learning`` module handed
in by the caller (``agents.learning.policy``, imported by ``evaluate.py`` only when policies are asked for), so
this layer imports neither torch nor Stable-Baselines3.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from agents.control.controllers import BASELINE_NAMES, baseline_controllers
from crane_env.physics.params import CraneParams

from .scenarios import CONTROL_DT

__all__ = ["Entry", "PolicyLoadError", "baseline_entries", "eval_env_kwargs", "learned_entries", "split_names"]

# Keys of a policy's env_kwargs that do not change the physics or the controller's view of it; the evaluation
# sets or overrides them itself.
_IGNORED_ENV_KEYS = {"rope_length_range", "payload_mass_range", "target_range", "initial_swing_range",
                     "render_mode", "terminate_on_delivery", "episode_time_limit", "physics_dt"}
_REWARD_KEYS = {"progress_weight", "time_weight", "swing_weight", "deflection_weight", "cabin_weight",
                "final_error_weight", "delivery_bonus", "failure_penalty"}


class PolicyLoadError(RuntimeError):
    """A policy named explicitly could not be loaded."""


@dataclass
class Entry:
    """One evaluated controller: its name, the predictor, the env kwargs it runs in and its control period."""

    name: str
    predictor: object
    env_kwargs: dict = field(default_factory=dict)
    control_dt: float = CONTROL_DT
    notes: list = field(default_factory=list)


def split_names(text: str) -> list[str]:
    """The names of a comma- or space-separated list."""
    return [p for p in (s.strip() for s in text.replace(",", " ").split()) if p]


def eval_env_kwargs(policy) -> tuple[dict, float, list[str]]:
    """(env kwargs that matter for the physics, control period, notes) for a learned policy: its
    ``dynamics_kwargs`` (agents.learning.policy) or ``env_kwargs``, less what the evaluation sets itself
    (randomisation, reward weights, horizon, termination; physics_dt is the evaluation's for every controller)."""
    kw = getattr(policy, "dynamics_kwargs", None)
    if kw is None:
        kw = getattr(policy, "env_kwargs", None)
    kw = dict(kw or {})
    notes = []
    control_dt = float(kw.pop("control_dt", CONTROL_DT))
    trained_dt = kw.get("physics_dt")
    for key in list(kw):
        if key in _IGNORED_ENV_KEYS or key in _REWARD_KEYS:
            kw.pop(key)
    if "params" in kw and isinstance(kw["params"], dict):
        kw["params"] = CraneParams(**kw["params"])
    if kw or control_dt != CONTROL_DT:
        shown = dict(kw, control_dt=control_dt)
        notes.append(f"runs in its own training env settings {shown} (baselines use the env defaults)")
    if trained_dt is not None:
        notes.append(f"trained with physics_dt = {trained_dt:g} s, evaluated with --physics-dt like every "
                     "controller")
    return kw, control_dt, notes


def baseline_entries(spec: str) -> list[Entry]:
    """The baselines of a --controllers spec: 'all' (:data:`agents.control.controllers.BASELINE_NAMES`), 'none'
    or names; ValueError naming an unknown one."""
    names = split_names(spec)
    if names == ["all"]:
        names = list(BASELINE_NAMES)
    elif names == ["none"]:
        names = []
    return [Entry(name, ctrl) for name, ctrl in baseline_controllers(names).items()]


def learned_entries(spec: str, learning) -> list[Entry]:
    """The learned policies of a --policies spec: 'none', 'shipped' or names, run folders and model files.

    ``learning`` provides ``SHIPPED``, ``resolve_policy_files`` and ``load_policy`` (``agents.learning.policy``).
    'shipped' loads those of ``learning.SHIPPED`` whose files exist (a name without files is not shipped: left
    out quietly) and notes and skips one that fails to load; an explicitly named policy must load
    (:class:`PolicyLoadError` otherwise)."""
    items = split_names(spec)
    if not items or items == ["none"]:
        return []
    shipped = items == ["shipped"]
    if shipped:
        items = []
        for name in learning.SHIPPED:
            try:
                learning.resolve_policy_files(name)
            except FileNotFoundError:
                continue
            items.append(name)
    out = []
    for item in items:
        try:
            policy = learning.load_policy(item)
        except Exception as exc:  # noqa: BLE001 - report any loading failure with the policy's name
            if shipped:
                print(f"note: shipped policy {item!r} skipped: {type(exc).__name__}: {exc}")
                continue
            raise PolicyLoadError(f"cannot load policy {item!r}: {type(exc).__name__}: {exc}") from exc
        if shipped or item.lower() in learning.SHIPPED:
            name = item.lower()
        else:
            path = Path(item)
            name = path.stem if path.suffix == ".zip" else path.name
        kw, control_dt, notes = eval_env_kwargs(policy)
        out.append(Entry(name, policy, kw, control_dt, notes))
    return out


def _trained_observed(entry):
    """What a learned policy observes: ``observed`` of its env arguments over its training env's registered
    ones (a policy trained on LadleCraneField-v0 observes the field env's quantities without naming them)."""
    kwargs = dict(entry.env_kwargs or {})
    if "observed" in kwargs:
        return kwargs["observed"]
    env_id = getattr(entry.predictor, "env_id", None)
    if env_id:
        import gymnasium as gym

        import crane_env  # noqa: F401  (registers the env ids)

        try:
            return dict(gym.spec(env_id).kwargs).get("observed")
        except gym.error.Error:
            return None
    return None


def _names(observed) -> tuple[str, ...]:
    from crane_env.envs.spec import observed_names

    return observed_names(observed)


def layout_mismatch(trained, observed, env: str) -> str:
    """Why a policy that observes ``trained`` cannot run on ``env`` (e.g. "the suite's env"), which observes
    ``observed`` (names, None: LadleCrane-v0's)."""
    trained, observed = _names(trained), _names(observed)
    missing = [q for q in trained if q not in observed]
    if missing:
        return f"it observes {', '.join(missing)}, which {env} does not sense"
    return f"it observes {trained}, {env} {observed}"


def runnable_on(entries: list, observed=None) -> tuple[list, list]:
    """(the learned entries that observe ``observed`` (names; None: LadleCrane-v0's), [(name, reason)] of the
    others), the way :func:`agents.evaluation.suite_report.controller_factories` sorts a suite's: a shipped family
    ("ppo") runs as its member that observes them."""
    keep, skipped = [], []
    for entry in entries:
        trained = _names(_trained_observed(entry))
        variant_for = getattr(entry.predictor, "variant_for", None)
        if trained != _names(observed) and (variant_for is None or variant_for(observed) is None):
            skipped.append((entry.name, layout_mismatch(trained, observed, "this env")))
            continue
        keep.append(entry)
    return keep, skipped
