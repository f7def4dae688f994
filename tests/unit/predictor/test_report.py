"""``blockcopy report`` on a small hand-made recording whose online predictions are known exactly.

The trial: pick stock/0 (1 → 5 s), place on cell/0 (→ 10 s), pick stock/1 (→ 14 s), a mismatch at
17 s (no episode), the re-pick of stock/1 (17 → 20 s), place on cell/1 (→ 25 s). The "predictor"
predicts every 10 ms, the right object from exactly 1 s before each action and a wrong one before.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from blockcopy.cli import main as cli_main
from predictor.report import report_main, t_prior_grid
from runtime.keys import GAME_EVENTS, GAME_STATE, INTENT_PICK, INTENT_PLACE, SessionKeys
from runtime.messages import Candidate, GameEvent, GameObject, GameState, HeldPiece, IntentPrediction
from runtime.recording import RecordingWriter
from tests.support.bad_files import KINDS, write_bad_file

NS = 1_000_000_000
MS = 1_000_000
KEYS = SessionKeys("s1")
TIME_SCALE = 2.0
LATENCY_REAL_MS = 20
GRIPPER_NS = 1_300 * MS
# (t_s, kind, object, block type)
ACTIONS = [
    (1, "trial_start", None, None),
    (5, "pick", "stock/0", 0),
    (10, "place", "cell/0", 0),
    (14, "pick", "stock/1", 1),
    (17, "mismatch", "cell/4", 1),
    (20, "pick", "stock/1", 1),
    (25, "place", "cell/1", 1),
    (26, "trial_complete", None, None),
]
STOCK = [f"stock/{k}" for k in range(4)]
CELLS = [f"cell/{i}" for i in range(24)]


def _held_at(t_ns: int) -> int | None:
    """The held block type: from the gripper closing after a pick to the next place or mismatch."""
    held = None
    for t_s, kind, _, block_type in ACTIONS:
        if kind == "pick" and t_s * NS + GRIPPER_NS <= t_ns:
            held = block_type
        elif kind in ("place", "mismatch") and t_s * NS <= t_ns:
            held = None
    return held


def _state(t_ns: int, seq: int) -> GameState:
    done = {obj for t_s, kind, obj, _ in ACTIONS if kind == "place" and t_s * NS <= t_ns}
    objects = [
        GameObject(id=s, kind="stock", block_type=k, orientation=0, x_mm=80, y_mm=100 + 80 * k, size_mm=65)
        for k, s in enumerate(STOCK)
    ] + [
        GameObject(
            id=c,
            kind="cell",
            block_type=i % 4,
            orientation=0,
            x_mm=400.0 + 77 * (i % 6),
            y_mm=130.0 + 77 * (i // 6),
            size_mm=65,
            complete=c in done,
        )
        for i, c in enumerate(CELLS)
    ]
    held = _held_at(t_ns)
    return GameState(
        t_ns=t_ns,
        seq=seq,
        trial=0,
        running=True,
        objects=objects,
        held=None if held is None else HeldPiece(block_type=held, orientation=0, from_id=f"stock/{held}"),
        gripper="open" if held is None else "closed",
        gripper_progress=0.0,
        tip_x_mm=None,
        tip_y_mm=None,
        placed=len(done),
        to_place=24,
    )


def _prediction(t_ns: int, seq: int) -> IntentPrediction | None:
    """Right from 1 s before the next action of the current kind, wrong before."""
    action = "pick" if _held_at(t_ns) is None else "place"
    upcoming = [(t_s * NS, obj) for t_s, kind, obj, _ in ACTIONS if kind == action and t_s * NS >= t_ns]
    if not upcoming:
        return None
    action_ns, chosen = upcoming[0]
    ids = STOCK if action == "pick" else CELLS
    predicted = chosen if action_ns - t_ns <= NS else next(i for i in ids if i != chosen)
    rest = 0.2 / (len(ids) - 1)
    candidates = [Candidate(id=i, probability=0.8 if i == predicted else rest) for i in ids]
    return IntentPrediction(
        t_ns=t_ns,
        seq=seq,
        action=action,
        candidates=candidates,
        predicted_id=predicted,
        compute_ns=50_000,
        model="svm",
        cpu_ns=40_000 if t_ns // 10_000_000 % 2 else None,  # recordings made before cpu_ns have none
    )


def write_recording(path: Path, with_predictor: bool = True) -> Path:
    meta = {
        "participant": "P07",
        "session": KEYS.session,
        "trial": "2",
        "trial_name": "main-2",
        "source": "live",
        "time_scale": str(TIME_SCALE),
    }
    lag_ns = round(LATENCY_REAL_MS * MS * TIME_SCALE)  # session ns
    with RecordingWriter(path, meta) as w:
        for seq, t_ns in enumerate(range(NS - 40 * MS, 26 * NS, NS // 30)):
            w.write(KEYS.data(*GAME_STATE), _state(t_ns, seq), t_ns + lag_ns)
        for seq, (t_s, kind, obj, block_type) in enumerate(ACTIONS):
            ev = GameEvent(t_ns=t_s * NS, seq=seq, trial=0, kind=kind, object_id=obj, block_type=block_type)
            w.write(KEYS.data(*GAME_EVENTS), ev, t_s * NS + lag_ns)
        if with_predictor:
            seqs = {"pick": 0, "place": 0}
            for t_ns in range(NS, 26 * NS, 10 * MS):
                p = _prediction(t_ns, 0)
                if p is not None:
                    p = IntentPrediction(
                        **{**{f: getattr(p, f) for f in p.__struct_fields__}, "seq": seqs[p.action]}
                    )
                    seqs[p.action] += 1
                    stream = INTENT_PICK if p.action == "pick" else INTENT_PLACE
                    w.write(KEYS.data(*stream), p, t_ns + lag_ns)
    return path


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("report")
    assert report_main(write_recording(root / "trial.mcap"), root / "out") == 0
    return root / "out"


def test_files_and_episodes(report_dir: Path) -> None:
    names = sorted(p.name for p in (report_dir / "episodes").iterdir())
    assert names == ["01-pick.png", "02-place.png", "03-pick.png", "04-pick.png", "05-place.png"]
    assert all(p.stat().st_size > 5_000 for p in (report_dir / "episodes").iterdir())
    assert (report_dir / "accuracy.png").stat().st_size > 5_000
    report = json.loads((report_dir / "report.json").read_text())
    assert report["episodes"] == {"pick": 3, "place": 2, "total": 5, "skipped": 0}
    episodes = report["episode_list"]
    assert [e["after_mismatch"] for e in episodes] == [False, False, False, True, False]
    assert [e["duration_s"] for e in episodes] == [4.0, 5.0, 4.0, 3.0, 5.0]
    assert report["metadata"]["participant"] == "P07"
    assert report["metadata"]["models"] == ["svm"]


def test_accuracy_is_right_from_one_second(report_dir: Path) -> None:
    report = json.loads((report_dir / "report.json").read_text())
    for action in ("pick", "place"):
        assert report["accuracy"][action] == {"0": 1.0, "0.5": 1.0, "1": 1.0, "1.5": 0.0, "3": 0.0}
        curve = np.array(report["accuracy_vs_t_prior"][action])
        t = np.array(report["accuracy_vs_t_prior"]["t_prior_s"])
        np.testing.assert_array_equal(curve, np.where(t <= 1.0 + 1e-9, 1.0, 0.0))
    assert len(report["accuracy_vs_t_prior"]["t_prior_s"]) == len(t_prior_grid()) == 301
    assert report["chance"]["pick"] == pytest.approx(1 / 4)  # 4 stock pieces, each with open cells
    assert report["chance"]["place"] == pytest.approx(1 / 6)  # 6 open cells of the held type


def test_timing(report_dir: Path) -> None:
    report = json.loads((report_dir / "report.json").read_text())
    assert report["compute_ms"] == {"p50": 0.05, "p99": 0.05, "max": 0.05}
    assert report["compute_cpu_ms"] == {"p50": 0.04, "p99": 0.04, "max": 0.04}  # those that have it
    assert report["latency_ms"] == {"p50": LATENCY_REAL_MS, "p99": LATENCY_REAL_MS, "max": LATENCY_REAL_MS}
    n = report["predictions"]
    # Every 10 ms in [1, 26) s but when no pick follows, (20, 21.3) and [25, 26) s; place while held:
    # [6.3, 10), [15.3, 17), [21.3, 25) s.
    total = 2500 - 129 - 100
    assert n == {"pick": total - 910, "place": 370 + 170 + 370, "total": total}


def test_markdown_links_resolve(report_dir: Path) -> None:
    text = (report_dir / "report.md").read_text()
    links = re.findall(r"\]\(([^)]+)\)", text)
    assert "accuracy.png" in links
    assert len([link for link in links if link.startswith("episodes/")]) == 5
    for link in links:
        assert (report_dir / link).is_file(), link
    assert "| pick | 100.0 % | 100.0 % | 100.0 % | 0.0 % | 0.0 % | 25.0 % |" in text


def test_without_predictor_is_a_clear_error(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    path = write_recording(tmp_path / "no-intent.mcap", with_predictor=False)
    assert report_main(path, tmp_path / "out") == 2
    assert "ran without the predictor role" in caplog.text
    assert cli_main(["report", str(path), "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out" / "report.md").exists()


@pytest.mark.parametrize("kind", KINDS)
def test_a_file_that_is_no_recording_is_a_clear_error(
    kind: str, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    path = tmp_path / "trial.mcap"
    write_bad_file(path, kind, write_recording(tmp_path / "whole.mcap"))
    assert cli_main(["report", str(path), "--out", str(tmp_path / "out")]) == 2
    assert f"report: {path}: " in caplog.text
    assert not (tmp_path / "out").exists()
