"""Shared test set-up. Helpers live in the ``tests.support`` package (pytest puts the repository
on the path: ``pythonpath`` in ``pyproject.toml``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.support.sessions import blockcopy


@pytest.fixture(scope="session")
def trained_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A live model (the paper's SVM) trained on a small simulated study, made once per run: what
    the live predictor and the assistance tests load."""
    tmp = tmp_path_factory.mktemp("model")
    sim = blockcopy(
        "simulate", "--participants", "3", "--trials", "1", "--seed", "11", "--out", str(tmp / "sim")
    )
    assert sim.returncode == 0, sim.stderr[-2000:]
    train = blockcopy("train", str(tmp / "sim"), "--out", str(tmp / "model"))
    assert train.returncode == 0, train.stderr[-2000:]
    return tmp / "model"
