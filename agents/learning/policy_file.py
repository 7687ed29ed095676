"""A shipped policy as one self-describing file: the Stable-Baselines3 model zip with one extra entry,
``ladlecrane.json``, holding the policy's metadata (algorithm, env id and settings, recipe, command, versions)
and the frozen ``VecNormalize`` observation statistics as plain arrays.

SB3's loader reads only the entries it knows (``data``, ``*.pth``, ``_stable_baselines3_version``,
``system_info.txt``) and ignores this one; :func:`agents.learning.policy.load_policy` reads it, so loading a
shipped policy unpickles nothing of this project's (SB3's own ``data`` entry may still hold pickled objects).
"""

from __future__ import annotations

import json
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ENTRY", "ObservationNormalizer", "read_entry", "write_policy_file"]

#: Name of the extra zip entry.
ENTRY = "ladlecrane.json"
FORMAT = 1


@dataclass(frozen=True)
class ObservationNormalizer:
    """Frozen ``VecNormalize`` observation statistics: ``clip((obs - mean) / sqrt(var + epsilon), +-clip_obs)``
    as float32 when ``norm_obs``, the observation unchanged otherwise (bit for bit what
    ``VecNormalize.normalize_obs`` returns)."""

    mean: np.ndarray
    var: np.ndarray
    epsilon: float
    clip_obs: float
    norm_obs: bool = True

    @classmethod
    def from_vecnormalize(cls, vn) -> ObservationNormalizer:
        return cls(np.array(vn.obs_rms.mean, dtype=np.float64), np.array(vn.obs_rms.var, dtype=np.float64),
                   float(vn.epsilon), float(vn.clip_obs), bool(vn.norm_obs))

    @classmethod
    def from_dict(cls, d: dict, where: str) -> ObservationNormalizer:
        try:
            out = cls(np.array(d["mean"], dtype=np.float64), np.array(d["var"], dtype=np.float64),
                      float(d["epsilon"]), float(d["clip_obs"]), bool(d["norm_obs"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{where}: corrupt observation statistics ({type(exc).__name__}: {exc})") from exc
        if out.mean.ndim != 1 or out.mean.shape != out.var.shape or np.any(out.var < 0):
            raise ValueError(f"{where}: corrupt observation statistics (mean {out.mean.shape}, var {out.var.shape})")
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"mean": self.mean.tolist(), "var": self.var.tolist(), "epsilon": self.epsilon,
                "clip_obs": self.clip_obs, "norm_obs": self.norm_obs}

    @property
    def shape(self) -> tuple[int, ...]:
        return self.mean.shape

    def __call__(self, obs) -> np.ndarray:
        if not self.norm_obs:
            return obs
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs,
                       self.clip_obs).astype(np.float32)


def read_entry(zip_path: Path) -> tuple[dict[str, Any], ObservationNormalizer | None] | None:
    """(metadata, observation statistics or None) from the ``ladlecrane.json`` entry; None without one."""
    try:
        with zipfile.ZipFile(zip_path) as zf:
            if ENTRY not in zf.namelist():
                return None
            raw = zf.read(ENTRY)
    except (zipfile.BadZipFile, OSError) as exc:
        raise ValueError(f"{zip_path}: not a readable Stable-Baselines3 model file ({exc})") from exc
    where = f"{zip_path}:{ENTRY}"
    try:
        entry = json.loads(raw.decode("utf-8"))
        metadata = dict(entry["metadata"])
        stats = entry.get("observation_normalization")
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{where}: corrupt policy metadata ({type(exc).__name__}: {exc})") from exc
    return metadata, (None if stats is None else ObservationNormalizer.from_dict(stats, where))


def write_policy_file(model_zip: Path, out_zip: Path, metadata: dict[str, Any],
                      normalizer: ObservationNormalizer | None) -> Path:
    """Copy the SB3 model file ``model_zip`` to ``out_zip`` with the ``ladlecrane.json`` entry (replaced if the
    source has one); the other entries are copied byte for byte."""
    entry = {"format": FORMAT, "metadata": metadata,
             "observation_normalization": None if normalizer is None else normalizer.to_dict()}
    out_zip = Path(out_zip)
    out_zip.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=out_zip.parent, suffix=".zip.tmp", delete=False) as tmp:
        tmp_path = Path(tmp.name)
    try:
        with zipfile.ZipFile(model_zip) as src, zipfile.ZipFile(tmp_path, "w") as dst:
            for info in src.infolist():
                if info.filename != ENTRY:
                    dst.writestr(info, src.read(info.filename))
            dst.writestr(ENTRY, json.dumps(entry, indent=1) + "\n", compress_type=zipfile.ZIP_DEFLATED)
        tmp_path.chmod(0o644)
        shutil.move(tmp_path, out_zip)
    finally:
        tmp_path.unlink(missing_ok=True)
    return out_zip
