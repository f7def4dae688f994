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

FORMAT = "blockcopy.intent-model"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"

#: Types outside skops' default trust that our model files may contain; anything else is refused.
TRUSTED_TYPES = (
    "predictor.features.PickProfile",
    "predictor.features.PlaceProfile",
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
    path = model_dir / MANIFEST
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError as err:
        raise ModelFileError(f"{model_dir}: no {MANIFEST}: not a blockcopy model directory") from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ModelFileError(f"{path}: not JSON ({err}): not a blockcopy model manifest") from err
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        got = manifest.get("format") if isinstance(manifest, dict) else type(manifest).__name__
        raise ModelFileError(f"{path}: format {got!r}, expected {FORMAT!r}")
    if manifest.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(
            f"{path}: format_version {manifest.get('format_version')!r}, expected {FORMAT_VERSION}"
        )
    _check_versions(path, manifest.get("versions", {}))
    return manifest


def _minor(version: str) -> tuple[str, ...]:
    return tuple(version.split(".")[:2])


def _check_versions(path: Path, saved: dict[str, str]) -> None:
    here = library_versions()
    for lib in ("scikit-learn", "skops"):
        if _minor(str(saved.get(lib, "?"))) != _minor(here[lib]):
            raise ModelFileError(
                f"{path}: saved with {lib} {saved.get(lib)!r}, this is {here[lib]}: "
                "retrain the model (fitted estimators are not portable across versions)"
            )


def load_models(model_dir: Path) -> tuple[dict[str, dict[str, Any]], FeatureParams, dict[str, Any]]:
    """The fitted models by action and name, their feature parameters and the manifest."""
    model_dir = Path(model_dir)
    manifest = read_manifest(model_dir)
    models: dict[str, dict[str, Any]] = {}
    for action, entry in manifest.get("files", {}).items():
        if action not in ACTIONS:
            raise ModelFileError(
                f"{model_dir}: unknown action {action!r} in manifest, expected {list(ACTIONS)}"
            )
        models[action] = _load_file(model_dir, entry)
    try:
        params = FeatureParams(**manifest["features"])
    except (KeyError, TypeError) as err:
        raise ModelFileError(f"{model_dir}: manifest features {manifest.get('features')!r}: {err}") from err
    return models, params, manifest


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
    return loaded
