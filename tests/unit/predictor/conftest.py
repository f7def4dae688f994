"""A small synthetic study shared by the predictor's tests (written once per session)."""

from __future__ import annotations

from pathlib import Path

import pytest

from predictor.cli import train_main
from tests.support.predictor_synthetic import write_study


@pytest.fixture(scope="session")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """3 participants x 2 trials (+ 1 practice each), 8 places per trial."""
    root = tmp_path_factory.mktemp("study")
    write_study(root, participants=3, trials=2, seed=1, n_places=8)
    return root


@pytest.fixture(scope="session")
def model_dir(study: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Every model trained on :func:`study` and saved (``blockcopy train``)."""
    out = tmp_path_factory.mktemp("model")
    assert train_main([study], out) == 0
    return out
