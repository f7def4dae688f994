"""Saved models: a round trip, and clear errors for files that are not ours or were altered."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import skops.io as sio
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from predictor.errors import ModelFileError
from predictor.persist import MANIFEST, load_models


def _copy(src: Path, dst: Path) -> Path:
    dst.mkdir()
    for f in src.iterdir():
        (dst / f.name).write_bytes(f.read_bytes())
    return dst


def test_round_trip(model_dir: Path) -> None:
    models, params, manifest = load_models(model_dir)
    assert set(models) == {"pick", "place"} and set(models["place"]) == {"svm", "boost", "joint"}
    assert params.sigma_mm == 60.0 and params.window == 300
    assert manifest["training"]["place_episodes"] > 0 and "scikit-learn" in manifest["versions"]
    rows = np.zeros((2, 304))  # W + matches, complete, step_rank, type_rank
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


def _with_manifest(model_dir: Path, d: Path, manifest: object) -> Path:
    _copy(model_dir, d)
    (d / MANIFEST).write_text(json.dumps(manifest))
    return d


def _mutated(model_dir: Path, path: tuple[str, ...], value: object) -> dict[str, object]:
    manifest = json.loads((model_dir / MANIFEST).read_text())
    node = manifest
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return dict(manifest)


MALFORMED: dict[str, tuple[tuple[str, ...], object, str]] = {
    "files as a list": (("files",), ["pick.skops", "place.skops"], "files is a list, expected a mapping"),
    "no files": (("files",), {}, "files has no entry for ['pick', 'place']"),
    "an entry as a list": (("files", "place"), ["place.skops"], "files.place is a list, expected"),
    "a digest as a number": (("files", "place", "sha256"), 12345, "files.place is a dict, expected"),
    "versions as a string": (("versions",), "1.5", "versions is '1.5', expected a mapping"),
    "a version as a mapping": (("versions", "scikit-learn"), {"major": 1}, "saved with scikit-learn a dict"),
    "features as a list": (("features",), [60, 4, 75], "features is a list, expected a mapping"),
    "an unknown feature": (("features", "colour"), "blue", "unexpected keyword argument 'colour'"),
    "a window as text": (("features", "window_s"), "4", "features.window_s '4', expected 0 to 1e6"),
    "a gap filling we do not have": (("features", "gap_fill"), "guess", "features.gap_fill 'guess'"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_a_malformed_manifest_is_refused(case: str, model_dir: Path, tmp_path: Path) -> None:
    path, value, message = MALFORMED[case]
    d = _with_manifest(model_dir, tmp_path / "m", _mutated(model_dir, path, value))
    with pytest.raises(ModelFileError, match=re.escape(message)):
        load_models(d)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("[" * 100_000 + "]" * 100_000, "not JSON"),
        ('{"format": ' + "[" * 5000 + "]" * 5000 + "}", "not JSON"),
        (" " * (2 << 20), "more than 1048576 bytes"),
        (b"\xff\xfe{}", "not JSON"),
    ],
    ids=["nested 100,000 deep", "a nested format", "over 1 MiB", "not UTF-8"],
)
def test_a_manifest_that_is_no_json_we_read_is_refused(
    content: str | bytes, message: str, tmp_path: Path
) -> None:
    path = tmp_path / MANIFEST
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(ModelFileError, match=message):
        load_models(tmp_path)


def test_a_manifest_that_is_a_directory_is_refused(tmp_path: Path) -> None:
    (tmp_path / MANIFEST).mkdir()
    with pytest.raises(ModelFileError, match="cannot read"):
        load_models(tmp_path)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=8), children, max_size=3)
    ),
    max_leaves=10,
)
MANIFEST_KEYS = [
    ("format",), ("format_version",), ("versions",), ("versions", "skops"), ("files",), ("files", "pick"),
    ("files", "pick", "file"), ("files", "pick", "sha256"), ("features",), ("features", "sigma_mm"),
    ("features", "gap_fill"),
]  # fmt: skip


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(MANIFEST_KEYS), value=json_values)
def test_any_value_anywhere_in_the_manifest_is_refused_or_loads(
    key: tuple[str, ...], value: object, model_dir: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    d = _with_manifest(model_dir, tmp_path_factory.mktemp("m") / "model", _mutated(model_dir, key, value))
    try:
        models, _, _ = load_models(d)
    except ModelFileError:
        return
    assert set(models) == {"pick", "place"}
