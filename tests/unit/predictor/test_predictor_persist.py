"""Saved models: a round trip, and clear errors for files that are not ours or were altered."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import skops.io as sio

from predictor.cli import train_main
from predictor.errors import ModelFileError
from predictor.persist import MANIFEST, load_models


@pytest.fixture(scope="module")
def model_dir(study: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("model")
    assert train_main([study], out) == 0
    return out


def _copy(src: Path, dst: Path) -> Path:
    dst.mkdir()
    for f in src.iterdir():
        (dst / f.name).write_bytes(f.read_bytes())
    return dst


def test_round_trip(model_dir: Path) -> None:
    models, params, manifest = load_models(model_dir)
    assert set(models) == {"pick", "place"} and set(models["place"]) == {"svm", "boost"}
    assert params.sigma_mm == 60.0 and params.window == 300
    assert manifest["training"]["place_episodes"] > 0 and "scikit-learn" in manifest["versions"]
    rows = np.zeros((2, 302))
    assert models["place"]["svm"].predict_proba(rows).shape == (2, 2)


def test_not_ours(tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match=r"no manifest\.json"):
        load_models(tmp_path)
    (tmp_path / MANIFEST).write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(ModelFileError, match="format 'something-else'"):
        load_models(tmp_path)


def test_tampered_file_is_refused(model_dir: Path, tmp_path: Path) -> None:
    d = _copy(model_dir, tmp_path / "m")
    data = bytearray((d / "place.skops").read_bytes())
    data[len(data) // 2] ^= 0xFF
    (d / "place.skops").write_bytes(bytes(data))
    with pytest.raises(ModelFileError, match=r"SHA-256 .* altered"):
        load_models(d)


def test_untrusted_type_is_refused_even_with_a_matching_hash(model_dir: Path, tmp_path: Path) -> None:
    import hashlib
    from fractions import Fraction

    d = _copy(model_dir, tmp_path / "m")
    sio.dump({"svm": Fraction(1, 3)}, d / "place.skops")  # a type that is not on our list
    manifest = json.loads((d / MANIFEST).read_text())
    manifest["files"]["place"]["sha256"] = hashlib.sha256((d / "place.skops").read_bytes()).hexdigest()
    (d / MANIFEST).write_text(json.dumps(manifest))
    with pytest.raises(ModelFileError, match="not trusted"):
        load_models(d)


def test_incompatible_versions(model_dir: Path, tmp_path: Path) -> None:
    d = _copy(model_dir, tmp_path / "m")
    manifest = json.loads((d / MANIFEST).read_text())
    manifest["versions"]["scikit-learn"] = "0.24.2"
    (d / MANIFEST).write_text(json.dumps(manifest))
    with pytest.raises(ModelFileError, match=r"scikit-learn .0\.24\.2."):
        load_models(d)
