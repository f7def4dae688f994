"""Importing GAIPAT: a small copy in the dataset's exact layout with faults put in, two real
participants, and every participant of the shared subset.

The data are read at test time from ``$BLOCKCOPY_GAIPAT_DIR``, else ``../shared/data/gaipat`` beside
the repository, and never committed; the tests are skipped when they are absent
(see tests/support/testdata.py).
"""

from __future__ import annotations

import csv
import json
import shutil
import time
from collections import Counter
from pathlib import Path

import pytest

from devices.gaipat import import_gaipat, import_gaipat_main
from devices.gaipat.importer import SUMMARY_FILE
from runtime.messages import GameEvent, ScreenGaze
from runtime.recording import read_messages, read_metadata
from tests.support.testdata import GAIPAT_DIR, requires_gaipat

DATA = GAIPAT_DIR
REMOTE, HEAD_MOUNTED = "6581999", "21053630"
#: Its ``house`` logs block 10's grasp and release with block 11's timestamps (events.csv rows 3-6,
#: states.csv the same): out of time order.
REPEATED_TIMES = "48302448"
GAZE_ROWS = 400

pytestmark = requires_gaipat


def copy_head(src: Path, dst: Path, rows: int | None = None) -> None:
    """The header and the first ``rows`` data rows (all if ``None``) of a real file."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    lines = src.read_text().splitlines(keepends=True)
    dst.write_text("".join(lines if rows is None else lines[: rows + 1]))


def copy_figure(participant: str, figure: str, root: Path) -> Path:
    src, dst = DATA / "participants" / participant / figure, root / "participants" / participant / figure
    for side in ("table", "screen"):
        for name in ("events", "states"):
            copy_head(src / side / f"{name}.csv", dst / side / f"{name}.csv")
        for name in ("gazepoints", "pupil_info"):
            copy_head(src / side / f"{name}.csv", dst / side / f"{name}.csv", GAZE_ROWS)
    return dst


def append(path: Path, line: str) -> int:
    """Add a line; return its line number."""
    with path.open("a") as f:
        f.write(line + "\n")
    return len(path.read_text().splitlines())


def grasps(events_csv: Path) -> int:
    with events_csv.open() as f:
        return sum(1 for row in csv.reader(f) if len(row) == 3 and row[1] == "grasp")


def events_of(path: Path, key: str | None = None) -> Counter[str]:
    messages = read_messages(path, None if key is None else [key])
    return Counter(m.message.kind for m in messages if isinstance(m.message, GameEvent))


def recorded_figures(participant: str) -> list[str]:
    with (DATA / "setup" / "participants.csv").open() as f:
        row = next(r for r in csv.DictReader(f) if r["id"] == participant)
    return [k for k in ("car", "tb", "house", "sc", "tc", "tsb") if row.get(k) == "1"]


def test_a_copy_with_faults_imports_what_is_good_and_reports_the_rest(tmp_path: Path) -> None:
    root = tmp_path / "gaipat"
    shutil.copytree(DATA / "setup", root / "setup")
    car = copy_figure(REMOTE, "car", root)
    bad_gaze = [
        append(car / "table" / "gazepoints.csv", line) for line in ("1706191999000,0.5", "nan,0.1,0.1")
    ]
    bad_event = append(car / "table" / "events.csv", "1706191999001,grasp")
    tb = copy_figure(REMOTE, "tb", root)
    (tb / "table" / "states.csv").unlink()
    copy_figure(HEAD_MOUNTED, "car", root)
    (root / "participants" / "62449968").mkdir()  # listed, calibration impossible, no data

    report = import_gaipat(root, tmp_path / "out")

    assert sorted((f.participant, f.figure) for f in report.imported) == [
        (HEAD_MOUNTED, "car"),
        (REMOTE, "car"),
    ]
    rows = {(str(f.path.relative_to(root)), f.line) for f in report.skipped}
    car_rel = f"participants/{REMOTE}/car/table"
    assert {(f"{car_rel}/gazepoints.csv", n) for n in bad_gaze} | {
        (f"{car_rel}/events.csv", bad_event)
    } <= rows
    reasons = {str(f.path.relative_to(root)): f.reason for f in report.skipped if not f.line}
    assert "lacks ['table/states.csv']" in reasons[f"participants/{REMOTE}/tb"]
    assert "without data" in reasons["participants/62449968"]
    for participant in (REMOTE, HEAD_MOUNTED):
        for figure in set(recorded_figures(participant)) - {"car", "tb"}:
            assert reasons[f"participants/{participant}/{figure}"].startswith("missing figure")
    for f in report.imported:
        assert events_of(f.path)["pick"] == grasps(
            DATA / "participants" / f.participant / "car/table/events.csv"
        )
        assert f.messages["fusion/gaze"] == GAZE_ROWS
    assert (f"{car_rel}/gazepoints.csv", bad_gaze[0]) in rows
    assert report.lines()[0].startswith(
        f"GAIPAT {root} -> {tmp_path / 'out'}: 2 recordings of 2 participants"
    )


def test_two_real_participants(tmp_path: Path) -> None:
    assert import_gaipat_main(DATA, tmp_path, [REMOTE, HEAD_MOUNTED]) == 0
    assert (tmp_path / SUMMARY_FILE).read_text().startswith("GAIPAT ")
    paths = sorted(tmp_path.rglob("*.mcap"))
    assert {p.parent.name for p in paths} == {REMOTE, HEAD_MOUNTED}
    for path in paths:
        meta = read_metadata(path)
        session = meta["blockcopy.session"]
        participant, figure = session["participant"], session["trial_name"]
        assert session["setup"] == ("remote" if participant == REMOTE else "head_mounted")
        prefix = f"bc/gaipat-{participant}/"
        channels = json.loads(meta["blockcopy.summary"]["channels"])
        assert {k[len(prefix) :] for k in channels} == {
            "fusion/gaze",
            "screen/gaze",
            "game/state",
            "game/events",
        }
        assert all(c["gaps"] == 0 and c["messages"] > 0 for c in channels.values())
        events = DATA / "participants" / participant / figure / "table" / "events.csv"
        kinds = events_of(path, prefix + "game/events")
        assert kinds["pick"] == grasps(events)
        assert kinds["trial_start"] == kinds["trial_complete"] == 1
        gaze = [m.message for m in read_messages(path, [prefix + "fusion/gaze"])]
        valid = [g for g in gaze if isinstance(g, ScreenGaze) and g.valid]
        assert len(valid) > 0.1 * len(gaze)
        assert sum(g.on_screen for g in valid) >= 0.95 * len(valid)
        assert all(0 <= g.x_mm <= 760 and 0 <= g.y_mm <= 380 for g in valid if g.on_screen)  # type: ignore[operator]


@pytest.mark.slow
def test_the_whole_shared_subset_imports_within_a_minute(tmp_path: Path) -> None:
    start = time.monotonic()
    report = import_gaipat(DATA, tmp_path)
    seconds = time.monotonic() - start
    assert seconds < 60, f"full import took {seconds:.1f} s"
    figure_dirs = [d for d in (DATA / "participants").glob("*/*") if (d / "table" / "states.csv").is_file()]
    assert len(report.imported) == len(figure_dirs)
    assert len(report.participants) == len({d.parent.name for d in figure_dirs})
    assert all(
        DATA.resolve() in f.path.resolve().parents or f.path.resolve() == DATA.resolve()
        for f in report.skipped
    )
    skipped_grasps = sum(
        1
        for f in report.skipped
        if f.line and f.path.name == "events.csv" and _line(f.path, f.line).split(",")[1] == "grasp"
    )
    picks = sum(f.events.get("pick", 0) for f in report.imported)
    assert picks + skipped_grasps == sum(grasps(d / "table" / "events.csv") for d in figure_dirs)


def fewest_out_of_order(times: list[int]) -> int:
    """The fewest rows to drop to put ``times`` in order, by the plain O(n²) recurrence (longest
    non-decreasing subsequence ending at each row): a check apart from the importer's own."""
    if times == sorted(times):
        return 0
    longest: list[int] = []
    for i, t in enumerate(times):
        longest.append(1 + max((longest[j] for j in range(i) if times[j] <= t), default=0))
    return len(times) - max(longest)


def test_a_real_figure_with_rows_out_of_order_loses_no_more_rows_than_it_must(tmp_path: Path) -> None:
    root = tmp_path / "gaipat"
    shutil.copytree(DATA / "setup", root / "setup")
    house = root / "participants" / REPEATED_TIMES / "house"
    shutil.copytree(DATA / "participants" / REPEATED_TIMES / "house", house)

    report = import_gaipat(root, tmp_path / "out", [REPEATED_TIMES])

    (figure,) = report.imported
    assert report.repaired == []  # its start is before every event and sample
    for name in ("table/events.csv", "table/states.csv", "table/gazepoints.csv", "screen/gazepoints.csv"):
        with (house / name).open() as f:
            times = [int(row[0]) for row in list(csv.reader(f))[1:]]
        dropped = [
            f.line for f in report.skipped if f.path == house / name and "out of time order" in f.reason
        ]
        assert len(dropped) == fewest_out_of_order(times), name
    events = house / "table" / "events.csv"
    rows = {f.line: f.reason for f in report.skipped if f.path == events}
    assert rows.keys() == {5, 6}  # the grasp of block 10 out of order, so its release is of a block not held
    assert "1704723482124 (line 4) and 1704723482124 (line 6)" in rows[5]
    assert [f.line for f in report.skipped if f.path == house / "table" / "states.csv"] == [5]
    assert figure.events["pick"] == grasps(events) - 1
    assert figure.events["place"] + figure.events.get("mismatch", 0) == grasps(events) - 1


def _line(path: Path, line: int) -> str:
    return path.read_text().splitlines()[line - 1]
