"""``train`` and ``evaluate`` say how far they are: a line per stage off a terminal, a bar on one."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from blockcopy.cli import main as cli_main
from predictor.progress import reporting, stage


def test_evaluate_reports_loading_and_folds_line_by_line(
    study: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="predictor")
    args = ["evaluate", str(study), "--out", str(tmp_path), "--protocol", "kfold5"]
    assert cli_main([*args, "--max-prior-s", "0.1", "--no-gap-comparison"]) == 0
    lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("evaluate: ")]
    assert "evaluate: loading 9 recordings (9)" in lines  # 3 people x (2 trials + 1 practice)
    assert "evaluate: 10 folds (10)" in lines  # 5 per action
    assert any(line.startswith("evaluate: 10 folds done in") for line in lines)


def test_train_reports_its_fits(study: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger="predictor")
    assert cli_main(["train", str(study), "--out", str(tmp_path / "m")]) == 0
    lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("train: ")]
    assert "train: fitting (6)" in lines and any(line.startswith("train: fitting done") for line in lines)


def test_a_stage_outside_a_command_is_silent_and_a_bar_counts(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger="predictor")
    stage("quiet", 3).advance(3)
    assert not caplog.records
    with reporting("evaluate", bar=True):
        s = stage("steps", 2)
        s.advance()
        s.advance()
    assert not caplog.records  # the bar draws on the terminal, it does not log
