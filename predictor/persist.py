"""Saving and loading trained models: skops files (never pickle) behind a hashed manifest.

A model directory holds ``manifest.json`` and one skops file per action. Loading checks, before any
object is built: the manifest's format, the library versions (scikit-learn and skops must match in
major.minor, since fitted estimators are not portable across them), each file's SHA-256, and that
every type the file would construct is on :data:`TRUSTED_TYPES`. skops builds objects from a
description and never unpickles, so a file that fails any check runs no code.
"""

from __future__ import annotations

import hashlib
import json
import platform
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import scipy
import sklearn
import skops
import skops.io as sio

from predictor.dataset import ACTIONS
from predictor.errors import ModelFileError
from predictor.models import FeatureParams
from predictor.series import GAP_FILLS

FORMAT = "blockcopy.intent-model"
#: 2: rows carry the task's step ranks (a pick's context is 3 columns, a place's 4).
FORMAT_VERSION = 2
MANIFEST = "manifest.json"
#: Bytes a manifest may have (ours have about 2 kB).
MAX_MANIFEST_BYTES = 1 << 20

#: Types outside skops' default trust that our model files may contain; anything else is refused.
TRUSTED_TYPES = (
    "predictor.features.PickProfile",
    "predictor.features.PlaceProfile",
    "predictor.joint.JointLogit",
    "predictor.summary.ProfileSummary",
    "sklearn.calibration._CalibratedClassifier",
    "sklearn.calibration._SigmoidCalibration",
    "sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor",
)


def library_versions() -> dict[str, str]:
    from runtime import __version__

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "scikit-learn": sklearn.__version__,
        "skops": skops.__version__,
        "blockcopy": __version__,
    }


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_models(
    out: Path, models: dict[str, dict[str, Any]], params: FeatureParams, training: dict[str, Any]
) -> Path:
    """Write ``models[action][name]`` (fitted) to the directory ``out``; returns the manifest path."""
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, dict[str, Any]] = {}
    for action, by_name in models.items():
        path = out / f"{action}.skops"
        sio.dump(by_name, path)
        files[action] = {"file": path.name, "sha256": _sha256(path), "models": sorted(by_name)}
    manifest = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "versions": library_versions(),
        "features": asdict(params),
        "training": training,
        "files": files,
    }
    path = out / MANIFEST
    path.write_text(json.dumps(manifest, indent=2, sort_keys=True, default=str))
    return path


def read_manifest(model_dir: Path) -> dict[str, Any]:
    """The manifest of ``model_dir``, checked for its format, versions and the shape of every entry
    that loading reads; :class:`ModelFileError` for anything else."""
    path = model_dir / MANIFEST
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_MANIFEST_BYTES + 1)
    except FileNotFoundError as err:
        raise ModelFileError(f"{model_dir}: no {MANIFEST}: not a blockcopy model directory") from err
    except OSError as err:
        raise ModelFileError(f"{path}: cannot read ({err.strerror})") from err
    if len(raw) > MAX_MANIFEST_BYTES:
        raise ModelFileError(f"{path}: more than {MAX_MANIFEST_BYTES} bytes: not a blockcopy model manifest")
    try:
        manifest = json.loads(raw.decode())
    except (ValueError, RecursionError) as err:  # not UTF-8, not JSON, nested past Python's stack
        reason = str(err)[:120] or type(err).__name__
        raise ModelFileError(f"{path}: not JSON ({reason}): not a blockcopy model manifest") from err
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        got = manifest.get("format") if isinstance(manifest, dict) else type(manifest).__name__
        raise ModelFileError(f"{path}: format {_show(got)}, expected {FORMAT!r}")
    if manifest.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(
            f"{path}: format_version {_show(manifest.get('format_version'))}, expected {FORMAT_VERSION}"
            " (a model saved by another version: train it again with blockcopy train)"
        )
    _check_versions(path, _mapping(path, manifest, "versions"))
    files = _mapping(path, manifest, "files")
    missing = [a for a in ACTIONS if a not in files]
    if missing:
        raise ModelFileError(
            f"{path}: files has no entry for {missing}, expected one per action {list(ACTIONS)}"
        )
    for action, entry in files.items():
        if action not in ACTIONS:
            raise ModelFileError(f"{path}: unknown action {_show(action)} in files, expected {list(ACTIONS)}")
        if not isinstance(entry, dict) or not all(isinstance(entry.get(k), str) for k in ("file", "sha256")):
            raise ModelFileError(
                f"{path}: files.{action} is {_show(entry)}, expected {{file, sha256}} strings"
            )
    _mapping(path, manifest, "features")
    return manifest


def _mapping(path: Path, manifest: dict[str, Any], key: str) -> dict[str, Any]:
    value = manifest.get(key)
    if not isinstance(value, dict):
        raise ModelFileError(f"{path}: {key} is {_show(value)}, expected a mapping")
    return value


def _show(value: Any) -> str:
    """A value of the manifest in a message: its repr, cut short (a manifest is not trusted)."""
    text = repr(value) if not isinstance(value, dict | list) else f"a {type(value).__name__}"
    return text if len(text) <= 80 else text[:79] + "…"


def _minor(version: str) -> tuple[str, ...]:
    return tuple(version.split(".")[:2])


def _check_versions(path: Path, saved: dict[str, Any]) -> None:
    here = library_versions()
    for lib in ("scikit-learn", "skops"):
        version = saved.get(lib)
        if _minor(version if isinstance(version, str) else "?") != _minor(here[lib]):
            raise ModelFileError(
                f"{path}: saved with {lib} {_show(saved.get(lib))}, this is {here[lib]}: "
                "retrain the model (fitted estimators are not portable across versions)"
            )


def load_models(model_dir: Path) -> tuple[dict[str, dict[str, Any]], FeatureParams, dict[str, Any]]:
    """The fitted models by action and name, their feature parameters and the manifest."""
    model_dir = Path(model_dir)
    manifest = read_manifest(model_dir)
    params = _features(model_dir, manifest["features"])
    models = {action: _load_file(model_dir, entry) for action, entry in manifest["files"].items()}
    return models, params, manifest


def _features(model_dir: Path, features: dict[str, Any]) -> FeatureParams:
    """The manifest's feature parameters: positive finite numbers and a known gap filling."""
    try:
        params = FeatureParams(**features)
    except TypeError as err:
        raise ModelFileError(f"{model_dir}: manifest features {_show(features)}: {err}") from err
    for name in ("sigma_mm", "window_s", "rate_hz"):
        value = getattr(params, name)
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < 1e6:
            raise ModelFileError(f"{model_dir}: manifest features.{name} {_show(value)}, expected 0 to 1e6")
    if params.gap_fill not in GAP_FILLS:
        raise ModelFileError(
            f"{model_dir}: manifest features.gap_fill {_show(params.gap_fill)}, expected {GAP_FILLS}"
        )
    return params


def _load_file(model_dir: Path, entry: dict[str, Any]) -> dict[str, Any]:
    path = model_dir / Path(str(entry.get("file", ""))).name
    if not path.is_file():
        raise ModelFileError(f"{path}: listed in the manifest but missing")
    digest = _sha256(path)
    if digest != entry.get("sha256"):
        raise ModelFileError(
            f"{path}: SHA-256 {digest} does not match the manifest's "
            f"{entry.get('sha256')!r}: the file was altered"
        )
    try:
        untrusted = sio.get_untrusted_types(file=path)
    except Exception as err:  # skops raises many types on a malformed archive
        raise ModelFileError(f"{path}: not a skops file ({type(err).__name__}: {err})") from err
    refused = sorted(set(untrusted) - set(TRUSTED_TYPES))
    if refused:
        raise ModelFileError(f"{path}: contains types that are not trusted: {refused}")
    try:
        loaded = sio.load(path, trusted=list(untrusted))
    except Exception as err:
        raise ModelFileError(f"{path}: cannot be loaded ({type(err).__name__}: {err})") from err
    if not isinstance(loaded, dict):
        raise ModelFileError(f"{path}: holds a {type(loaded).__name__}, expected a dict of models")
    listed = entry.get("models")
    if isinstance(listed, list) and sorted(map(str, loaded)) != sorted(map(str, listed)):
        raise ModelFileError(
            f"{path}: holds models {sorted(map(str, loaded))}, the manifest lists {_show(listed)}"
        )
    return loaded
