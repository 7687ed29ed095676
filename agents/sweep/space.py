"""What a sweep varies: the ``--grid`` and ``--space`` specs of ``python -m agents.sweep`` and the trial config.

A spec names a *sweep key*:

* ``seed``: the run's seed (``train.py --seed``);
* ``n_envs``: the number of parallel envs (``--n-envs``);
* ``env.KEY``: an env argument (``--env-kwargs KEY=...``), e.g. ``env.swing_weight``;
* any other name: a hyperparameter of the recipe (``-p KEY=...``), e.g. ``learning_rate``, ``gamma``, ``n_steps``.

``--grid KEY=V1,V2,...`` tries every value (Tune's ``grid_search``; several grid keys: every combination); a value
is written as on train.py's command line (YAML: ``1e-3``, ``lin_1e-3``, ``[64, 64]``, ``"dict(net_arch=[64])"``;
commas inside brackets, parentheses or quotes do not split).  ``--space KEY=DIST:ARGS`` samples:

    uniform:LOW:HIGH     loguniform:LOW:HIGH     quniform:LOW:HIGH:Q     qloguniform:LOW:HIGH:Q
    randint:LOW:HIGH     lograndint:LOW:HIGH     qrandint:LOW:HIGH:Q     (HIGH excluded, as numpy's)
    choice:V1,V2,...

A trial's config is a flat dict of sweep keys to values (``{"seed": 0, "learning_rate": 0.001}``);
:func:`plan_arguments` turns it with the sweep's fixed options into :func:`agents.learning.experiment.plan_run`
arguments.  Nothing here imports Ray until :func:`param_space` builds Tune's search space.
"""

from __future__ import annotations

from typing import Any

from agents.learning.hyperparams import ConfigError, parse_key_values

__all__ = ["DISTRIBUTIONS", "SPECIAL_KEYS", "cli_value", "param_space", "parse_grid", "parse_space",
           "plan_arguments", "split_values"]

#: Distributions of ``--space`` and their numeric arguments (choice takes a list of values).
DISTRIBUTIONS = {"uniform": 2, "loguniform": 2, "quniform": 3, "qloguniform": 3, "randint": 2, "lograndint": 2,
                 "qrandint": 3, "choice": None}
#: Sweep keys that are train.py options rather than hyperparameters (``env.KEY`` are env arguments).
SPECIAL_KEYS = ("seed", "n_envs")
_INTEGER = ("randint", "lograndint", "qrandint")


def split_values(text: str) -> list[str]:
    """Split ``text`` at the commas outside brackets, braces, parentheses and quotes."""
    out, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append(text[start:i])
            start = i + 1
    out.append(text[start:])
    return [part.strip() for part in out]


def _value(key: str, text: str, what: str) -> Any:
    """A value as train.py's ``-p`` reads it (YAML), except that ``1e-3`` is the number (YAML 1.1, which PyYAML
    reads, needs ``1.0e-3``)."""
    if text == "":
        raise ConfigError(f"{what} {key}: an empty value")
    value = parse_key_values([f"{key}={text}"], what)[key]
    if isinstance(value, str):
        try:
            return float(value) if value.strip().lower() not in ("nan", "inf", "-inf", "infinity") else value
        except ValueError:
            pass
    return value


def _check_key(key: str, what: str) -> str:
    key = key.strip()
    if not key or key in ("env_kwargs", "n_timesteps", "timesteps") or key == "env.":
        raise ConfigError(f"{what} {key!r}: not a sweep key (seed, n_envs, env.KEY or a hyperparameter; the "
                          "step budget is --timesteps)")
    return key


def parse_grid(items) -> dict[str, list[Any]]:
    """``["seed=0,1", "learning_rate=1e-3,3e-4"]`` -> ``{"seed": [0, 1], "learning_rate": [0.001, 0.0003]}``."""
    grid: dict[str, list[Any]] = {}
    for item in items or []:
        key, sep, values = item.partition("=")
        if not sep:
            raise ConfigError(f"--grid {item!r} must be KEY=V1,V2,...")
        key = _check_key(key, "--grid")
        if key in grid:
            raise ConfigError(f"--grid {key} given twice")
        grid[key] = [_value(key, v, "--grid") for v in split_values(values)]
    return grid


def parse_space(items) -> dict[str, list]:
    """``["learning_rate=loguniform:1e-4:1e-2", "n_steps=choice:64,128"]`` ->
    ``{"learning_rate": ["loguniform", 1e-4, 1e-2], "n_steps": ["choice", [64, 128]]}`` (JSON-friendly)."""
    space: dict[str, list] = {}
    for item in items or []:
        key, sep, spec = item.partition("=")
        dist, colon, args = spec.partition(":")
        if not sep or not colon:
            raise ConfigError(f"--space {item!r} must be KEY=DIST:ARGS (DIST one of {sorted(DISTRIBUTIONS)})")
        key, dist = _check_key(key, "--space"), dist.strip()
        if dist not in DISTRIBUTIONS:
            raise ConfigError(f"--space {key}: distribution {dist!r} must be one of {sorted(DISTRIBUTIONS)}")
        if key in space:
            raise ConfigError(f"--space {key} given twice")
        if dist == "choice":
            space[key] = [dist, [_value(key, v, "--space") for v in split_values(args)]]
            continue
        parts = args.split(":")
        if len(parts) != DISTRIBUTIONS[dist]:
            raise ConfigError(f"--space {key}={dist}: takes {DISTRIBUTIONS[dist]} numbers separated by ':'")
        try:
            nums = [int(float(p)) if dist in _INTEGER else float(p) for p in parts]
        except ValueError as exc:
            raise ConfigError(f"--space {key}={spec}: {exc}") from exc
        if nums[0] >= nums[1] or (dist.startswith(("log", "qlog")) and nums[0] <= 0):
            raise ConfigError(f"--space {key}={spec}: needs LOW < HIGH (and LOW > 0 on a log scale)")
        space[key] = [dist, *nums]
    return space


def param_space(grid: dict[str, list], space: dict[str, list]) -> dict[str, Any]:
    """Tune's ``param_space``: ``tune.grid_search`` for the grid keys, Tune's distributions for the space keys."""
    from ray import tune

    both = sorted(set(grid) & set(space))
    if both:
        raise ConfigError(f"{both} in both --grid and --space")
    out: dict[str, Any] = {key: tune.grid_search(list(values)) for key, values in grid.items()}
    for key, (dist, *args) in space.items():
        out[key] = tune.choice(list(args[0])) if dist == "choice" else getattr(tune, dist)(*args)
    return out


def cli_value(value) -> str:
    """``value`` written so that train.py's ``-p KEY=VALUE`` (YAML 1.1) reads it back: JSON, with floats in
    YAML 1.1's exponent form (``1.0e-05``, not ``1e-05``, which it reads as a string); strings as they are."""
    import json

    value = _plain(value)
    if isinstance(value, str):
        return value
    if isinstance(value, float):
        text = repr(value)
        mantissa, e, exponent = text.partition("e")
        if e:
            text = f"{mantissa if '.' in mantissa else mantissa + '.0'}e{exponent if exponent[0] in '+-' else '+' + exponent}"
        return text
    return json.dumps(value)


def _plain(value):
    """Python scalars for numpy ones (Tune's samplers return numpy numbers)."""
    if hasattr(value, "item") and not isinstance(value, (str, bytes, list, dict)):
        try:
            return value.item()
        except (TypeError, ValueError):
            return value
    return value


def plan_arguments(config: dict[str, Any], fixed: dict[str, Any]) -> dict[str, Any]:
    """:func:`~agents.learning.experiment.plan_run` keyword arguments of one trial: the sweep's fixed options
    ``fixed`` (algo, env, env_kwargs, timesteps, n_envs, seed, vec, hyperparams, params, eval_freq,
    eval_episodes, checkpoint_freq, device) with the trial's ``config`` (sweep keys, see the module docstring)
    applied: ``seed``/``n_envs`` replace the option, ``env.KEY`` joins env_kwargs, the rest joins params."""
    env_kwargs = dict(fixed.get("env_kwargs") or {})
    params = dict(fixed.get("params") or {})
    seed, n_envs = fixed.get("seed"), fixed.get("n_envs")
    for key, value in config.items():
        value = _plain(value)
        if key == "seed":
            seed = int(value)
        elif key == "n_envs":
            n_envs = int(value)
        elif key.startswith("env."):
            env_kwargs[key[4:]] = value
        else:
            params[key] = value
    return {
        "algo": fixed.get("algo"), "env": fixed.get("env"), "env_kwargs": env_kwargs or None,
        "timesteps": fixed.get("timesteps"), "n_envs": n_envs, "seed": seed, "vec": fixed.get("vec"),
        "hyperparams": fixed.get("hyperparams"), "params": params, "eval_freq": fixed.get("eval_freq"),
        "eval_episodes": fixed.get("eval_episodes"), "checkpoint_freq": fixed.get("checkpoint_freq"),
        "device": fixed.get("device") or "cpu",
    }
