"""Hyperparameter files of train.py, in rl-zoo3's format (sections keyed by env id, ``default`` as fallback).

Keys beside the algorithm's constructor arguments, as in rl-zoo3: ``n_timesteps``, ``n_envs``, ``policy``,
``normalize`` (true/false or a dict / ``"dict(...)"`` string of VecNormalize arguments), ``env_kwargs``,
``env_wrapper`` and ``vec_env_wrapper`` (a class path, or a one-key dict {path: kwargs}, or a list of these),
``policy_kwargs`` (a dict or a ``"dict(...)"`` string, with ``nn`` = torch.nn), schedules ``"lin_<value>"``.
Errors are :class:`ConfigError` (a ValueError) naming the key or file.
"""

from __future__ import annotations

import importlib
import inspect
import json
from pathlib import Path
from typing import Any

import yaml

__all__ = ["ALGOS", "META_KEYS", "ConfigError", "algo_class", "check_model_kwargs", "default_hyperparams_file",
           "hyperparams_dir", "import_object", "model_kwargs", "normalize_kwargs", "parse_key_values",
           "read_hyperparams", "wrapper_specs"]

ALGOS = ("ppo", "sac")

#: Keys of a hyperparameter section that are not constructor arguments of the algorithm.
META_KEYS = ("n_timesteps", "n_envs", "policy", "normalize", "env_kwargs", "env_wrapper", "frame_stack",
             "callback", "vec_env_wrapper", "monitor_kwargs")


class ConfigError(ValueError):
    """A training configuration that cannot run (the message names the setting and what is allowed)."""


def hyperparams_dir() -> Path:
    """``agents/hyperparams`` (located through importlib.resources)."""
    from importlib.resources import files

    return Path(str(files("agents") / "hyperparams"))


def default_hyperparams_file(algo: str) -> Path:
    return hyperparams_dir() / f"{algo}.yml"


def _parse_value(text: str):
    """A command-line value: YAML scalar/list/dict syntax (true, 1e-4, [64, 64], {a: 1}) or a plain string."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if isinstance(value, str):  # YAML 1.1 reads 1e-4 (no dot) as a string; a number is meant
        try:
            return float(value) if value.strip().lower() not in ("nan", "inf", "-inf", "+inf") else value
        except ValueError:
            return value
    return value


def parse_key_values(items, what: str) -> dict[str, Any]:
    """``["a=1", "b=x"]`` or one JSON/YAML mapping string -> dict."""
    out: dict[str, Any] = {}
    for item in items or []:
        item = item.strip()
        if item.startswith("{"):
            try:
                value = json.loads(item)
            except ValueError:
                value = _parse_value(item)
            if not isinstance(value, dict):
                raise ConfigError(f"{what} {item!r} is not a mapping")
            out.update(value)
            continue
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"{what} {item!r} must be key=value or a JSON object")
        out[key.strip()] = _parse_value(value)
    return out


def read_hyperparams(path: Path, algo: str, env_id: str) -> dict[str, Any]:
    """The section for ``env_id`` (else ``default``) of an rl-zoo3-style file; a file whose top level is keyed
    by algorithm (``ppo:``, ``sac:``) is entered at ``algo`` first."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"hyperparameter file {path} not found")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"hyperparameter file {path} is not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"hyperparameter file {path} must hold a mapping")
    if algo in data and isinstance(data[algo], dict):
        data = data[algo]
    for key in (env_id, "default"):
        if key in data and isinstance(data[key], dict):
            return dict(data[key])
    raise ConfigError(f"no section {env_id!r} or 'default' in {path} (sections: {sorted(data)})")


def _restricted_eval(text: str, what: str):
    import torch.nn as nn

    try:
        return eval(text, {"__builtins__": {}}, {"dict": dict, "list": list, "tuple": tuple, "nn": nn,  # noqa: S307
                                                 "True": True, "False": False, "None": None})
    except Exception as exc:  # noqa: BLE001
        raise ConfigError(f"cannot read {what} = {text!r}: {exc}") from None


def _schedule(value, what: str):
    from stable_baselines3.common.utils import LinearSchedule

    if isinstance(value, str):
        kind, _, initial = value.partition("_")
        try:
            initial = float(initial)
        except ValueError:
            raise ConfigError(f"{what} = {value!r}: schedules are written lin_<value>") from None
        if kind != "lin":
            raise ConfigError(f"{what} = {value!r}: only linear schedules (lin_<value>) are known")
        return LinearSchedule(initial, 0.0, 1.0)
    return float(value)


def wrapper_specs(spec, key: str = "env_wrapper") -> list[tuple[str, dict]]:
    """``env_wrapper`` / ``vec_env_wrapper`` value -> [(class path, kwargs), ...]."""
    if spec is None:
        return []
    items = spec if isinstance(spec, list) else [spec]
    out = []
    for item in items:
        if isinstance(item, str):
            out.append((item, {}))
        elif isinstance(item, dict) and len(item) == 1:
            (name, kwargs), = item.items()
            out.append((name, dict(kwargs or {})))
        else:
            raise ConfigError(f"{key} entry {item!r} must be a class path or {{path: kwargs}}")
    return out


def import_object(path: str):
    """The object at dotted ``path`` (``agents.learning.wrappers.TargetMix``)."""
    module, _, name = path.rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ConfigError(f"cannot import {path!r}: {exc}") from None


def algo_class(algo: str):
    import stable_baselines3 as sb3

    classes = {"ppo": sb3.PPO, "sac": sb3.SAC}
    if algo not in classes:
        raise ConfigError(f"algo = {algo!r} must be one of {sorted(classes)}")
    return classes[algo]


def model_kwargs(algo: str, hp: dict[str, Any]) -> dict[str, Any]:
    """Constructor arguments of the algorithm from a hyperparameter section."""
    kwargs = {k: v for k, v in hp.items() if k not in META_KEYS}
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if key in kwargs and not (isinstance(kwargs[key], (int, float)) and kwargs[key] < 0):
            kwargs[key] = _schedule(kwargs[key], key)
    if isinstance(kwargs.get("policy_kwargs"), str):
        kwargs["policy_kwargs"] = _restricted_eval(kwargs["policy_kwargs"], "policy_kwargs")
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    return kwargs


def check_model_kwargs(algo: str, kwargs: dict[str, Any]) -> None:
    """Refuse keys that are not constructor arguments of the algorithm (a misspelt ``-p`` key)."""
    cls = algo_class(algo)
    allowed = set(inspect.signature(cls.__init__).parameters) - {"self", "policy", "env", "seed", "device",
                                                                  "tensorboard_log", "verbose", "_init_setup_model"}
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise ConfigError(f"unknown hyperparameter(s) {unknown} for {algo.upper()}; allowed: {sorted(allowed)} "
                          f"and {list(META_KEYS)}")


def normalize_kwargs(hp: dict[str, Any]) -> dict[str, Any] | None:
    """VecNormalize arguments (None: no normalisation), gamma taken from the algorithm as rl-zoo3 does."""
    norm = hp.get("normalize", False)
    if isinstance(norm, str):
        norm = _restricted_eval(norm, "normalize")
    if norm is False or norm is None:
        return None
    kwargs = dict(norm) if isinstance(norm, dict) else {}
    if "gamma" in hp:
        kwargs["gamma"] = float(hp["gamma"])
    return kwargs
