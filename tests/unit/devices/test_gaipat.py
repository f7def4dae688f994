"""The GAIPAT importer's parts on small hand-written CSV files (the dataset's layout, made-up rows)."""

from __future__ import annotations

import itertools
import random
from pathlib import Path

import pytest

from devices.gaipat.clock import FigureClock
from devices.gaipat.errors import LayoutError
from devices.gaipat.frame import table_frame
from devices.gaipat.game import EventConverter, StateConverter, StateLookup
from devices.gaipat.importer import import_gaipat, import_gaipat_main
from devices.gaipat.layout import discover, load_setup
from devices.gaipat.order import drop_time_outliers, longest_in_order
from devices.gaipat.records import GazeSample, TableEvent, TableEventKind, TableState
from devices.gaipat.tables import read_table
from devices.gaipat.world import PLACE_TOLERANCE_MM, Figure, block_type
from runtime.recording import read_messages, read_metadata

CUBE = (1 / 24, 1 / 12)  # a 2 x 2-stud cube on the 76 x 38 cm plate, in relative units
BRICK = (1 / 24, 1 / 6)
DISPLAY = (
    "id,x,y,x_mm,y_mm,x_pxl,y_pxl\n0,0.5,0.5,0,0,0,0\n1,48.5,0.5,76,0,2560,0\n"
    "2,48.5,24.5,76,38,2560,1440\n3,0.5,24.5,0,38,0,1440\n"
)
BLOCKS = "id,shape,color\n0,cube,blue\n1,brick,red\n2,cube,green\n"
PARTICIPANTS = (
    "id,setup,position,pupil,fovio,tobii,fig,other\np1,remote,sitting,NA,no_issue,slight_issues,1,1\n"
)
# block 1 at storage A (origin) goes to destination D1; block 0 is at D0 from the start.
A, D0, D1 = (0.0, 0.25), (0.5, 0.5), (0.5, 0.25)


def corners(x: float, y: float, size: tuple[float, float]) -> list[float]:
    w, h = size
    return [x, y, x + w, y, x + w, y + h, x, y + h]


def csv_line(values: list[object]) -> str:
    return ",".join(str(v) for v in values) + "\n"


INSTRUCTIONS = (
    "id,block,"
    + ",".join(
        [f"origin_{a}{k}" for k in range(4) for a in "xy"]
        + ["origin_level"]
        + [f"destin_{a}{k}" for k in range(4) for a in "xy"]
        + ["destin_level"]
    )
    + "\n"
    + csv_line([0, 0, *corners(0.1, 0.1, CUBE), 0, *corners(*D0, CUBE), 0])
    + csv_line([1, 1, *corners(*A, BRICK), 0, *corners(*D1, BRICK), 0])
)
STATE_HEADER = (
    "timestamp,"
    + ",".join(
        f"{b}_{c}"
        for b in range(3)
        for c in [f"{a}{k}" for k in range(4) for a in "xy"] + ["level", "holding"]
    )
    + "\n"
)


def state_line(t_ms: int, block1: tuple[float, float], held1: int = 0) -> str:
    poses = [
        (*corners(*D0, CUBE), 0, 0),
        (*corners(*block1, BRICK), 0, held1),
        (*corners(0.9, 0.9, CUBE), 0, 0),
    ]
    return csv_line([t_ms, *[v for pose in poses for v in pose]])


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def make_dataset(root: Path) -> Path:
    """A dataset of one participant ``p1`` with figure ``fig`` (and ``other`` missing)."""
    write(root / "setup" / "display.csv", DISPLAY)
    write(root / "setup" / "blocks.csv", BLOCKS)
    write(root / "setup" / "participants.csv", PARTICIPANTS)
    write(root / "setup" / "instructions_fig.csv", INSTRUCTIONS)
    write(root / "setup" / "instructions_other.csv", INSTRUCTIONS)
    fig = root / "participants" / "p1" / "fig"
    write(
        fig / "table" / "events.csv",
        "timestamp,event,block_id\n1000,start,nan\n2000,grasp,1\n3000,release,1\n4000,end,nan\n",
    )
    write(
        fig / "table" / "states.csv",
        STATE_HEADER + state_line(1000, A) + state_line(2000, A, 1) + state_line(3000, D1),
    )
    write(
        fig / "table" / "gazepoints.csv",
        "timestamp,x,y\n1001,0.5,0.5\n1017,nan,nan\n1033,0.25\n1049,0.1,0.2\n1065,abc,0.2\n1081,1.5,0.5\n",
    )
    write(fig / "screen" / "gazepoints.csv", "timestamp,x,y\n1002,0.5,0.5\n1019,nan,nan\n")
    return root


# --- tables and records ------------------------------------------------------------------------


def test_read_table_keeps_good_rows_and_names_file_and_line_of_bad_ones(tmp_path: Path) -> None:
    path = write(
        tmp_path / "gazepoints.csv",
        "timestamp,x,y\n10,0.1,0.2\n11,0.3\nnan,0.1,0.1\n13,x,0.1\n\n14,nan,0.5\n",
    )
    table = read_table(path, ["timestamp", "x", "y"], GazeSample.from_row)
    assert table.records == [GazeSample(10, 0.1, 0.2), GazeSample(14, None, None)]
    assert [(f.line, f.path) for f in table.faults] == [(3, path), (4, path), (5, path)]
    assert "2 fields, the header has 3" in table.faults[0].reason
    assert "timestamp is NaN" in table.faults[1].reason
    assert "'x' is not a number" in table.faults[2].reason
    assert str(table.faults[0]) == f"{path}:3: {table.faults[0].reason}"


def test_read_table_reports_a_header_without_the_needed_columns(tmp_path: Path) -> None:
    table = read_table(
        write(tmp_path / "e.csv", "time,what\n1,start\n"), ["timestamp", "event"], TableEvent.from_row
    )
    assert table.rows == []
    assert table.faults[0].line == 1 and "timestamp" in table.faults[0].reason


def test_events_need_a_block_for_grasp_and_release_only(tmp_path: Path) -> None:
    text = "timestamp,event,block_id\n1,start,nan\n2,grasp,nan\n3,grasp,4\n4,jump,1\n5,release,4.0\n"
    table = read_table(
        write(tmp_path / "events.csv", text), ["timestamp", "event", "block_id|block"], TableEvent.from_row
    )
    assert table.records == [
        TableEvent(1, "start", None),
        TableEvent(3, "grasp", 4),
        TableEvent(5, "release", 4),
    ]
    assert [f.line for f in table.faults] == [3, 5]
    assert "'jump'" in table.faults[1].reason


def test_the_readme_column_name_block_is_accepted(tmp_path: Path) -> None:
    table = read_table(
        write(tmp_path / "events.csv", "timestamp,event,block\n3,grasp,4\n"),
        ["timestamp", "event", "block_id|block"],
        TableEvent.from_row,
    )
    assert table.records == [TableEvent(3, "grasp", 4)]


def test_states_with_nan_corners_are_malformed(tmp_path: Path) -> None:
    bad = state_line(2000, A).replace("0.25", "nan", 1)
    path = write(tmp_path / "states.csv", STATE_HEADER + state_line(1000, A) + bad)
    table = read_table(path, ["timestamp"], TableState.parser([0, 1, 2]))
    assert [s.t_ms for s in table.records] == [1000]
    assert table.faults[0].line == 3 and "NaN" in table.faults[0].reason


# --- rows out of time order ------------------------------------------------------------------


def gaze_csv(times: list[int]) -> str:
    return "timestamp,x,y\n" + "".join(f"{t},0.5,0.5\n" for t in times)


def read_gaze(path: Path) -> list[int]:
    table = drop_time_outliers(read_table(path, ["timestamp", "x", "y"], GazeSample.from_row))
    return [g.t_ms for g in table.records]


def test_a_row_stamped_before_the_row_above_is_dropped_alone_and_named_with_its_neighbours(
    tmp_path: Path,
) -> None:
    path = write(tmp_path / "g.csv", "timestamp,x,y\n10,0,0\n20,0,0\n15,0,0\n20,0,0\n")
    table = drop_time_outliers(read_table(path, ["timestamp", "x", "y"], GazeSample.from_row))
    assert [g.t_ms for g in table.records] == [10, 20, 20]
    assert [(f.path, f.line, f.kind) for f in table.faults] == [(path, 4, "skipped")]
    assert "timestamp 15" in table.faults[0].reason
    assert "20 (line 3) and 20 (line 5)" in table.faults[0].reason


def test_equal_timestamps_are_in_order(tmp_path: Path) -> None:
    path = write(tmp_path / "g.csv", gaze_csv([10, 20, 20, 20, 15, 20, 30, 30]))
    assert read_gaze(path) == [10, 20, 20, 20, 20, 30, 30]


def test_of_two_rows_that_contradict_each_other_alone_the_later_is_dropped(tmp_path: Path) -> None:
    assert read_gaze(write(tmp_path / "g.csv", gaze_csv([10, 30, 20, 40]))) == [10, 30, 40]


def test_the_rows_kept_are_the_longest_time_ordered_subsequence_earliest_rows_first() -> None:
    rng = random.Random(15)
    for _ in range(500):
        times = [rng.randint(0, 4) for _ in range(rng.randint(0, 8))]
        in_order = (
            list(kept)
            for size in range(len(times), -1, -1)
            for kept in itertools.combinations(range(len(times)), size)  # earliest rows first
            if all(times[a] <= times[b] for a, b in itertools.pairwise(kept))
        )
        assert longest_in_order(times) == next(in_order), times


def figure_dir(root: Path) -> Path:
    return root / "participants" / "p1" / "fig"


def test_one_bogus_row_far_in_the_future_costs_that_row_alone(tmp_path: Path) -> None:
    root = make_dataset(tmp_path / "data")
    gaze = write(
        figure_dir(root) / "table" / "gazepoints.csv",
        gaze_csv([1001, 1017, 9_999_999_999_999, *range(1033, 3000, 16)]),
    )
    report = import_gaipat(root, tmp_path / "out")
    (dropped,) = [f for f in report.skipped if f.line]
    assert (dropped.path, dropped.line) == (gaze, 4)
    assert "timestamp 9999999999999" in dropped.reason
    assert "1017 (line 3) and 1033 (line 5)" in dropped.reason
    (figure,) = report.imported
    assert figure.messages["fusion/gaze"] == len(gaze.read_text().splitlines()) - 2


def test_one_bogus_row_stamped_zero_costs_that_row_alone_and_is_not_the_epoch(tmp_path: Path) -> None:
    root = make_dataset(tmp_path / "data")
    times = [1001, 1017, 1033, 0, 1049, 1065]
    gaze = write(figure_dir(root) / "table" / "gazepoints.csv", gaze_csv(times))
    report = import_gaipat(root, tmp_path / "out")
    (dropped,) = [f for f in report.skipped if f.line]
    assert (dropped.path, dropped.line) == (gaze, 5)
    assert "timestamp 0 " in dropped.reason
    assert "1033 (line 4) and 1049 (line 6)" in dropped.reason
    (figure,) = report.imported
    assert read_metadata(figure.path)["blockcopy.session"]["epoch_ns"] == str(1000 * 1_000_000)
    gaze_t_ns = [m.message.t_ns for m in read_messages(figure.path, ["bc/gaipat-p1/fusion/gaze"])]
    assert gaze_t_ns == [(t - 1000) * 1_000_000 for t in times if t]


LATE_START_EVENTS = [
    (4500, "start", "nan"),  # stamped after the first two grasps
    (2000, "grasp", 1),
    (3000, "release", 1),
    (3500, "grasp", 1),
    (4000, "release", 1),
    (5000, "grasp", 1),
    (6000, "release", 1),
    (7000, "end", "nan"),
]


def test_a_start_stamped_after_the_first_grasps_is_taken_from_the_data(tmp_path: Path) -> None:
    root = make_dataset(tmp_path / "data")
    table = figure_dir(root) / "table"
    events = write(
        table / "events.csv", "timestamp,event,block_id\n" + "".join(map(csv_line, LATE_START_EVENTS))
    )
    held = {2000, 3500, 5000}
    write(
        table / "states.csv",
        STATE_HEADER
        + state_line(1000, A)
        + "".join(state_line(t, D1, int(t in held)) for t, _, _ in LATE_START_EVENTS[1:-1]),
    )
    report = import_gaipat(root, tmp_path / "out")
    (figure,) = report.imported
    assert figure.events == {"trial_start": 1, "pick": 3, "place": 3, "trial_complete": 1}
    assert not [f for f in report.skipped if f.path == events]
    (repair,) = report.repaired
    assert (repair.path, repair.line, repair.kind) == (events, 2, "repaired")
    assert repair.reason == (
        "start row at 4500 ms contradicts the data (first grasp at 2000 ms, line 3):"
        " trial_start written at the figure's first sample, 1000 ms (table/states.csv)"
    )
    kinds = [
        (m.message.kind, m.message.t_ns)  # type: ignore[attr-defined]
        for m in read_messages(figure.path, ["bc/gaipat-p1/game/events"])
    ]
    assert kinds[0] == ("trial_start", 0)
    assert [t for _, t in kinds] == sorted(t for _, t in kinds)
    summary = report.lines()
    assert summary[summary.index("repaired (1):") + 1] == f"  {repair}"
    assert summary[0].endswith("3 skipped, 1 repaired")  # the missing figure and two bad gaze rows


def test_a_start_after_the_first_gaze_sample_is_moved_to_that_sample(tmp_path: Path) -> None:
    root = make_dataset(tmp_path / "data")
    write(figure_dir(root) / "table" / "gazepoints.csv", gaze_csv([990, 1001, 1017]))
    report = import_gaipat(root, tmp_path / "out")
    (repair,) = report.repaired
    assert (repair.path.name, repair.line) == ("events.csv", 2)
    assert repair.reason == (
        "start row at 1000 ms contradicts the data (table/gazepoints.csv starts at 990 ms):"
        " trial_start written at the figure's first sample, 990 ms (table/gazepoints.csv)"
    )
    (figure,) = report.imported
    assert read_metadata(figure.path)["blockcopy.session"]["epoch_ns"] == str(990 * 1_000_000)


def test_a_figure_without_a_start_gets_one_at_the_first_sample_reported_as_repaired(tmp_path: Path) -> None:
    root = make_dataset(tmp_path / "data")
    events = write(
        figure_dir(root) / "table" / "events.csv",
        "timestamp,event,block_id\n2000,grasp,1\n3000,release,1\n4000,end,nan\n",
    )
    report = import_gaipat(root, tmp_path / "out")
    assert [(f.path, f.line, f.reason) for f in report.repaired] == [
        (events, 0, "no start event: trial_start written at the first sample")
    ]
    assert not [f for f in report.skipped if f.path == events]
    (figure,) = report.imported
    assert figure.events["trial_start"] == 1


# --- frame, blocks, destinations ---------------------------------------------------------------


def test_table_frame_reads_display_csv_in_centimetres(tmp_path: Path) -> None:
    frame = table_frame(write(tmp_path / "display.csv", DISPLAY))
    assert (frame.width_mm, frame.height_mm) == (760.0, 380.0)
    assert frame.to_mm(1 / 24, 1 / 12) == pytest.approx((31.67, 31.67), abs=0.01)
    assert frame.contains(760.0, 0.0) and not frame.contains(761.0, 10.0)


def test_a_display_csv_that_is_not_a_table_is_a_layout_error(tmp_path: Path) -> None:
    in_mm = DISPLAY.replace(",76,", ",760,").replace(",38,", ",380,")
    with pytest.raises(LayoutError, match="7600 x 3800 mm"):
        table_frame(write(tmp_path / "display.csv", in_mm))


def test_block_type_is_colour_times_two_plus_shape(tmp_path: Path) -> None:
    setup = load_setup(make_dataset(tmp_path))
    assert [block_type(setup.blocks[b]) for b in (0, 1, 2)] == [0, 3, 4]


def test_a_release_rests_on_the_nearest_destination_within_the_tolerance(tmp_path: Path) -> None:
    setup = load_setup(make_dataset(tmp_path))
    figure = Figure.build("fig", 0, setup.instructions["fig"], setup.blocks, setup.table)
    states = read_table(
        write(tmp_path / "s.csv", STATE_HEADER + state_line(1, D1)), [], TableState.parser([0, 1, 2])
    )
    pose = states.records[0].blocks[1]
    assert figure.nearest_cell(pose) is figure.cells[1]
    near_mm = (PLACE_TOLERANCE_MM - 2) / 760
    far_mm = (PLACE_TOLERANCE_MM + 2) / 760
    for shift, expected in ((near_mm, "cell/1"), (far_mm, None)):
        moved = read_table(
            write(tmp_path / "m.csv", STATE_HEADER + state_line(1, (D1[0] + shift, D1[1]))),
            [],
            TableState.parser([0, 1, 2]),
        )
        cell = figure.nearest_cell(moved.records[0].blocks[1])
        assert (cell.id if cell else None) == expected


# --- game state and events ---------------------------------------------------------------------


def figure_and_states(tmp_path: Path) -> tuple[Figure, list[TableState]]:
    root = make_dataset(tmp_path)
    setup = load_setup(root)
    figure = Figure.build("fig", 0, setup.instructions["fig"], setup.blocks, setup.table)
    path = root / "participants" / "p1" / "fig" / "table" / "states.csv"
    return figure, read_table(path, [], TableState.parser([0, 1, 2])).records


def test_game_state_marks_pickable_blocks_complete_cells_and_the_held_block(tmp_path: Path) -> None:
    figure, states = figure_and_states(tmp_path)
    conv = StateConverter(figure, FigureClock(1000))
    start, holding, placed = (conv.convert(s) for s in states)
    objects = {o.id: o for o in start.objects}
    assert set(objects) == {"block/0", "block/1", "block/2", "cell/0", "cell/1"}
    assert [objects[i].present for i in ("block/0", "block/1", "block/2")] == [False, True, True]
    assert (objects["cell/0"].complete, objects["cell/1"].complete) == (True, False)
    assert objects["cell/1"].block_type == 3 and objects["cell/1"].size_mm == pytest.approx(63.33, abs=0.01)
    assert objects["cell/1"].x_mm == pytest.approx(0.5 * 760 + 31.67 / 2, abs=0.01)
    assert (start.t_ns, start.seq, start.held, start.placed, start.to_place) == (0, 0, None, 1, 2)
    assert holding.held is not None and holding.held.from_id == "block/1" and holding.gripper == "closed"
    assert not {o.id: o for o in holding.objects}["block/1"].present
    assert placed.held is None and placed.placed == 2 and placed.seq == 2
    assert {o.id: o for o in placed.objects}["cell/1"].complete


def test_events_become_pick_place_and_mismatch(tmp_path: Path) -> None:
    figure, states = figure_and_states(tmp_path)
    away = read_table(
        write(tmp_path / "away.csv", STATE_HEADER + state_line(5000, (0.9, 0.1))),
        [],
        TableState.parser([0, 1, 2]),
    ).records
    conv = EventConverter(figure, FigureClock(1000), StateLookup(states + away))
    rows: list[tuple[int, TableEventKind, int | None]] = [
        (1000, "start", None),
        (2000, "grasp", 1),
        (3000, "release", 1),
        (4500, "grasp", 1),
        (5000, "release", 1),
        (6000, "end", None),
    ]
    kinds = [conv.convert(TableEvent(t, k, b)) for t, k, b in rows]
    assert [(e.kind, e.object_id, e.t_ns) for e in kinds if not isinstance(e, str)] == [
        ("trial_start", None, 0),
        ("pick", "block/1", 1_000_000_000),
        ("place", "cell/1", 2_000_000_000),
        ("pick", "block/1", 3_500_000_000),
        ("mismatch", None, 4_000_000_000),
        ("trial_complete", None, 5_000_000_000),
    ]
    assert [e.seq for e in kinds if not isinstance(e, str)] == [0, 1, 2, 3, 4, 5]


def test_inconsistent_grasps_and_releases_are_refused_with_a_reason(tmp_path: Path) -> None:
    figure, states = figure_and_states(tmp_path)
    conv = EventConverter(figure, FigureClock(1000), StateLookup(states))
    assert "not held" in str(conv.convert(TableEvent(3000, "release", 1)))
    assert "not in setup/blocks.csv" in str(conv.convert(TableEvent(2000, "grasp", 7)))
    assert not isinstance(conv.convert(TableEvent(2000, "grasp", 1)), str)
    assert "already held" in str(conv.convert(TableEvent(2000, "grasp", 1)))
    assert "no table state at 3500 ms" in str(conv.convert(TableEvent(3500, "release", 1)))


# --- layout and the whole import ---------------------------------------------------------------


def test_discover_reports_missing_figures_empty_participants_and_incomplete_folders(tmp_path: Path) -> None:
    root = make_dataset(tmp_path)
    (root / "participants" / "p2").mkdir()
    write(root / "participants" / "p3" / "unknownfig" / "table" / "events.csv", "timestamp,event,block_id\n")
    write(root / "participants" / "p4" / "fig" / "table" / "events.csv", "timestamp,event,block_id\n")
    figures, faults = discover(load_setup(root))
    assert [(f.participant, f.figure) for f in figures] == [("p1", "fig")]
    reasons = {str(f.path.relative_to(root)): f.reason for f in faults}
    assert reasons["participants/p1/other"] == "missing figure: recorded per setup/participants.csv"
    assert "without data" in reasons["participants/p2"]
    assert "unknown figure 'unknownfig'" in reasons["participants/p3/unknownfig"]
    assert "table/gazepoints.csv" in reasons["participants/p4/fig"]


def test_discover_only_the_participants_asked_for(tmp_path: Path) -> None:
    figures, faults = discover(load_setup(make_dataset(tmp_path)), ["p9", "p1"])
    assert [f.participant for f in figures] == ["p1"]
    assert any(f.path.name == "p9" and f.reason == "no such participant folder" for f in faults)


def test_a_directory_that_is_not_the_dataset_is_a_layout_error(tmp_path: Path) -> None:
    with pytest.raises(LayoutError, match="setup"):
        load_setup(tmp_path)


def test_import_writes_our_channels_and_reports_the_bad_rows(tmp_path: Path) -> None:
    report = import_gaipat(make_dataset(tmp_path / "data"), tmp_path / "out")
    (figure,) = report.imported
    assert figure.path == tmp_path / "out" / "p1" / "00-fig.mcap"
    gaze_file = tmp_path / "data" / "participants" / "p1" / "fig" / "table" / "gazepoints.csv"
    assert sorted((f.path, f.line) for f in report.skipped if f.line) == [(gaze_file, 4), (gaze_file, 6)]
    messages = list(read_messages(figure.path))
    by_key: dict[str, list[object]] = {}
    for m in messages:
        by_key.setdefault(m.key, []).append(m.message)
    assert {k: len(v) for k, v in by_key.items()} == {
        "bc/gaipat-p1/game/events": 4,
        "bc/gaipat-p1/game/state": 3,
        "bc/gaipat-p1/fusion/gaze": 4,
        "bc/gaipat-p1/screen/gaze": 2,
    }
    gaze = by_key["bc/gaipat-p1/fusion/gaze"]
    assert [(g.valid, g.on_screen, g.seq) for g in gaze] == [  # type: ignore[attr-defined]
        (True, True, 0),
        (False, False, 1),
        (True, True, 2),
        (True, False, 3),
    ]
    assert (gaze[0].x_mm, gaze[0].y_mm, gaze[0].t_ns) == (380.0, 190.0, 1_000_000)  # type: ignore[attr-defined]
    assert [m.log_time_ns for m in messages] == sorted(m.log_time_ns for m in messages)
    meta = read_metadata(figure.path)["blockcopy.session"]
    assert {
        k: meta[k]
        for k in (
            "source",
            "participant",
            "trial",
            "trial_name",
            "practice",
            "setup",
            "posture",
            "tracker",
            "epoch_ns",
        )
    } == {
        "source": "gaipat",
        "participant": "p1",
        "trial": "0",
        "trial_name": "fig",
        "practice": "false",
        "setup": "remote",
        "posture": "sitting",
        "tracker": "Fovio FX3",
        "epoch_ns": str(1000 * 1_000_000),
    }
    assert not list((tmp_path / "out").rglob("*.partial"))


def test_a_block_held_over_its_destination_does_not_complete_it(tmp_path: Path) -> None:
    figure, _ = figure_and_states(tmp_path)
    regrasp = read_table(
        write(tmp_path / "r.csv", STATE_HEADER + state_line(1, D1, held1=1)), [], TableState.parser([0, 1, 2])
    ).records[0]
    state = StateConverter(figure, FigureClock(0)).convert(regrasp)
    assert not {o.id: o for o in state.objects}["cell/1"].complete
    assert state.placed == 1


def test_exit_status_says_whether_anything_was_imported(tmp_path: Path) -> None:
    assert import_gaipat_main(tmp_path / "nowhere", tmp_path / "out0", None) == 2
    root = make_dataset(tmp_path / "data")
    assert import_gaipat_main(root, tmp_path / "out1", ["p9"]) == 1
    assert import_gaipat_main(root, tmp_path / "out2", None) == 0
    summary = (tmp_path / "out2" / "import-summary.txt").read_text()
    assert "p1/00-fig.mcap" in summary and "gazepoints.csv:4" in summary
