"""Segmentation of a small hand-made MCAP recording into pick and place episodes."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import msgspec
import numpy as np
import pytest

from predictor.candidates import PickContext, PlaceContext
from predictor.episodes import load_dataset
from predictor.errors import DatasetError
from predictor.evaluate import SweepResult, action_report
from predictor.rows import build_rows
from predictor.scoring import EpisodeGrid
from runtime.keys import FUSION_GAZE, GAME_EVENTS, GAME_STATE, SessionKeys
from runtime.messages import GameEvent, GameObject, GameState, HeldPiece, ScreenGaze
from runtime.recording import RecordingWriter
from tests.support.sessions import blockcopy

MS = 1_000_000
STOCK = {0: (50.0, 50.0), 1: (50.0, 200.0), 2: (150.0, 50.0), 3: (150.0, 200.0)}
# 8 cells: types 0,0,1,1,2,2,3,3; cell/1 and cell/7 complete at the start.
CELL_TYPES = [0, 0, 1, 1, 2, 2, 3, 3]


def _cell_xy(i: int) -> tuple[float, float]:
    return 400.0 + 100.0 * (i % 4), 100.0 + 100.0 * (i // 4)


def _state(t_ns: int, complete: set[int], held: int | None) -> GameState:
    objs = [
        GameObject(id=f"stock/{k}", kind="stock", block_type=k, orientation=0, x_mm=x, y_mm=y, size_mm=60)
        for k, (x, y) in STOCK.items()
    ]
    objs += [
        GameObject(
            id=f"cell/{i}",
            kind="cell",
            block_type=t,
            orientation=0,
            x_mm=_cell_xy(i)[0],
            y_mm=_cell_xy(i)[1],
            size_mm=60,
            complete=i in complete,
        )
        for i, t in enumerate(CELL_TYPES)
    ]
    h = None if held is None else HeldPiece(block_type=held, orientation=0, from_id=f"stock/{held}")
    return GameState(
        t_ns=t_ns,
        trial=1,
        running=True,
        objects=objs,
        held=h,
        gripper="open",
        gripper_progress=0,
        tip_x_mm=None,
        tip_y_mm=None,
        placed=0,
        to_place=6,
    )


def write_handmade(
    path: Path,
    participant: str = "P1",
    practice: bool = False,
    gaze_from_ms: float = 0.0,
    extra: Sequence[tuple[str, object]] = (),
    relabel: dict[int, str] | None = None,
) -> None:
    """Gaze at stock/2 then pick it (1 s); look at cell/4 and place (2 s); pick stock/0, mismatch on
    cell/2, re-pick stock/0 and place on cell/0. A tracking gap at 0.5 s. ``gaze_from_ms``: the eye
    tracker's first sample (the game's events and states start at 0 all the same). ``extra``:
    ``(key, message)`` written as well, at the end. ``relabel``: event time (ms) -> another object id."""
    keys = SessionKeys("s1")
    events = [
        (0, "trial_start", None, None),
        (1000, "pick", "stock/2", 2),
        (3000, "place", "cell/4", 2),
        (4000, "pick", "stock/0", 0),
        (5000, "mismatch", "cell/2", None),
        (6000, "pick", "stock/0", 0),
        (7000, "place", "cell/0", 0),
    ]
    events = [(t, k, (relabel or {}).get(t, oid), bt) for t, k, oid, bt in events]
    looks = [
        (0, STOCK[2]),
        (1000, _cell_xy(4)),
        (3000, STOCK[0]),
        (4000, _cell_xy(2)),
        (5000, STOCK[0]),
        (6000, _cell_xy(0)),
    ]
    meta = {
        "participant": participant,
        "session": "s1",
        "trial": "1",
        "trial_name": "a",
        "practice": str(practice).lower(),
        "source": "batch",
    }
    with RecordingWriter(path, meta) as w:
        msgs: list[tuple[int, str, object]] = []
        for seq, t_ms in enumerate(np.arange(gaze_from_ms, 7200, 1000 / 75)):
            t = int(t_ms * MS)
            target = [xy for start, xy in looks if start <= t_ms][-1]
            gap = 500 <= t_ms < 600
            msgs.append(
                (
                    t,
                    keys.data(*FUSION_GAZE),
                    ScreenGaze(
                        t_ns=t,
                        seq=seq,
                        x_mm=None if gap else target[0],
                        y_mm=None if gap else target[1],
                        valid=not gap,
                        on_screen=not gap,
                    ),
                )
            )
        for seq, t_ms in enumerate(range(0, 7200, 33)):
            complete = {1, 7} | ({4} if t_ms >= 3000 else set()) | ({0} if t_ms >= 7000 else set())
            held = 2 if 1000 <= t_ms < 3000 else 0 if (4000 <= t_ms < 5000 or 6000 <= t_ms < 7000) else None
            msgs.append(
                (t_ms * MS, keys.data(*GAME_STATE), _with_seq(_state(t_ms * MS, complete, held), seq))
            )
        for seq, (t_ms, kind, oid, bt) in enumerate(events):
            msgs.append(
                (
                    t_ms * MS,
                    keys.data(*GAME_EVENTS),
                    GameEvent(t_ns=t_ms * MS, seq=seq, trial=1, kind=kind, object_id=oid, block_type=bt),
                )
            )
        for t, key, msg in sorted(msgs, key=lambda m: m[0]):
            w.write(key, msg, t)  # type: ignore[arg-type]
        for key, msg in extra:
            w.write(keys.data(*key.split("/")), msg, 7_300 * MS)  # type: ignore[arg-type]


def _with_seq(s: GameState, seq: int) -> GameState:
    import msgspec

    return msgspec.structs.replace(s, seq=seq)


def test_segmentation_labels_and_context(tmp_path: Path) -> None:
    write_handmade(tmp_path / "a.mcap")
    ds = load_dataset([tmp_path])
    picks, places = ds.of("pick"), ds.of("place")
    assert [p.candidates[p.label] for p in picks] == ["stock/2", "stock/0", "stock/0"]
    assert [p.after_mismatch for p in picks] == [False, False, True]
    assert [p.candidates[p.label] for p in places] == ["cell/4", "cell/0"]  # the mismatch is no episode
    trial = ds.trials[0]
    assert trial.rate_hz == 75.0 and len(trial.t_ns) == pytest.approx(7200 / (1000 / 75), abs=1)
    first = picks[0]
    assert (
        first.start_index == 0
        and trial.t_ns[first.action_index] <= 1000 * MS < trial.t_ns[first.action_index + 1]
    )
    assert isinstance(first.context, PickContext)
    assert first.context.partners[first.label] == ("cell/4", "cell/5")
    place = places[0]
    assert isinstance(place.context, PlaceContext)
    assert place.duration_ns == 2000 * MS
    assert [place.candidates[i] for i, m in enumerate(place.context.matches) if m] == ["cell/4", "cell/5"]
    assert place.context.complete[1] and place.context.complete[7] and not place.context.complete[4]
    # the second pick sees cell/4 complete: stock/2's only open partner is cell/5
    assert dict(zip(picks[1].candidates, picks[1].context.partners, strict=True))["stock/2"] == ("cell/5",)
    # gaze gap at 0.5 s: NaN distances for every object
    gap = (trial.t_ns >= 500 * MS) & (trial.t_ns < 600 * MS)
    assert np.isnan(trial.distances_mm[gap]).all() and not np.isnan(trial.distances_mm[~gap]).any()
    # the distance to the fixated stock piece is 0 just before the first pick (the gaze moves on at 1 s)
    assert trial.distances_mm[first.action_index - 1, trial.columns["stock/2"]] == pytest.approx(
        0.0, abs=1e-3
    )


def test_actions_before_the_first_gaze_sample_are_no_episodes(tmp_path: Path) -> None:
    """Gaze from 3.5 s: the first pick (1 s) and place (3 s) have no gaze at all and are skipped;
    the later ones are episodes as before."""
    write_handmade(tmp_path / "a.mcap", gaze_from_ms=3500.0)
    ds = load_dataset([tmp_path])
    picks, places = ds.of("pick"), ds.of("place")
    assert [p.candidates[p.label] for p in picks] == ["stock/0", "stock/0"]
    assert [p.candidates[p.label] for p in places] == ["cell/0"]
    assert all(e.action_index >= 0 for e in ds.episodes)


def test_an_action_on_a_non_candidate_is_an_episode_every_model_misses(tmp_path: Path) -> None:
    """It used to be dropped, which left it out of every accuracy (GAIPAT: 4 grasps, 3 releases)."""
    write_handmade(tmp_path / "a.mcap", relabel={1000: "stock/9"})
    ds = load_dataset([tmp_path])
    picks = ds.of("pick")
    assert len(picks) == 3 and picks[0].label == -1 and "stock/9" not in picks[0].candidates
    rows = build_rows(ds, "pick", 75, 10)
    assert rows.y[rows.episode == 0].sum() == 0
    perfect = rows.y.astype(float)  # a model that scores the true target highest
    assert EpisodeGrid.of(rows.episode, rows.y).correct(perfect).tolist() == [False, True, True]


def test_place_windows_before_the_pick_are_not_scored(tmp_path: Path) -> None:
    """The place's context (the held piece's type) is not known before the pick: a window ending
    before it is not scored, and the report says how many were left out at each t_prior."""
    write_handmade(tmp_path / "a.mcap")
    ds = load_dataset([tmp_path])
    rows = build_rows(ds, "place", 75, 200)
    since_pick = [e.action_index - e.start_index for e in rows.episodes]
    assert since_pick == [150, 75]  # picks 2 s and 1 s before their places, at 75 Hz
    scored = rows.scored(201)
    assert scored[:76].all() and scored[76:151].tolist() == [[True, False]] * 75 and not scored[151:].any()
    assert build_rows(ds, "pick", 75, 200).scored(201).all()
    n = len(rows.episodes)
    correct = {"dwell": np.ones((201, n), dtype=bool)}
    block = action_report(rows, SweepResult(correct, np.zeros(len(rows.y), dtype=bool)), 75.0)
    assert block["n_not_yet_known"][0] == 0 and block["n_not_yet_known"][100] == 1
    assert block["n_scored"][200] == 0 and block["accuracy"]["dwell"][200] is None
    assert block["accuracy"]["dwell"][100] == 1.0


def test_rows_reach_before_the_trial_as_gaps(tmp_path: Path) -> None:
    write_handmade(tmp_path / "a.mcap")
    ds = load_dataset([tmp_path])
    rows = build_rows(ds, "pick", 300, 300)
    X = rows.X(0)
    # first pick at 1 s = 75 samples: the 300-sample window holds 225 gaps before the recording starts
    assert np.isnan(X[0, : 300 - 76]).all() and not np.isnan(X[0, 300 - 75 : 300]).all()
    assert rows.y.sum() == 3
    with pytest.raises(ValueError, match="shift"):
        rows.X(301)


def test_practice_trials_are_skipped_and_bad_files_rejected(tmp_path: Path) -> None:
    write_handmade(tmp_path / "p.mcap", practice=True)
    with pytest.raises(DatasetError, match="no episodes"):
        load_dataset([tmp_path])
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file")
    with pytest.raises(DatasetError, match=r"junk\.mcap"):
        load_dataset([tmp_path / "junk.mcap"])


FAR_GAZE = ScreenGaze(t_ns=10**13, seq=541, x_mm=1.0, y_mm=2.0, valid=True, on_screen=True)  # 2.8 h on


def test_a_gaze_sample_far_from_the_trial_is_named_not_allocated_for(tmp_path: Path) -> None:
    write_handmade(tmp_path / "a.mcap", extra=[("fusion/gaze", FAR_GAZE)])
    with pytest.raises(DatasetError, match=r"a\.mcap: bc/s1/fusion/gaze message 541 \(t_ns 10000000000000\)"):
        load_dataset([tmp_path])


def test_a_state_with_too_many_objects_is_named(tmp_path: Path) -> None:
    cell = GameObject(id="o", kind="cell", block_type=0, orientation=0, x_mm=1, y_mm=1, size_mm=1)
    crowded = msgspec.structs.replace(
        _state(7_300 * MS, set(), None),
        seq=900,
        objects=[msgspec.structs.replace(cell, id=f"o/{i}") for i in range(300)],
    )
    write_handmade(tmp_path / "a.mcap", extra=[("game/state", crowded)])
    with pytest.raises(DatasetError, match=r"a\.mcap: bc/s1/game/state message 900: 312 objects"):
        load_dataset([tmp_path])


def test_a_value_out_of_range_in_a_file_is_named(tmp_path: Path) -> None:
    absurd = msgspec.structs.replace(FAR_GAZE, t_ns=7_250 * MS, x_mm=1e308)  # written by older code
    write_handmade(tmp_path / "a.mcap", extra=[("fusion/gaze", absurd)])
    with pytest.raises(DatasetError, match=r"a\.mcap: bc/s1/fusion/gaze message 541: .*<= 1000000"):
        load_dataset([tmp_path])


def test_evaluate_names_the_message_and_exits_2(tmp_path: Path) -> None:
    write_handmade(tmp_path / "a.mcap", extra=[("fusion/gaze", FAR_GAZE)])
    done = blockcopy("evaluate", str(tmp_path), "--out", str(tmp_path / "out"), timeout=120)
    assert done.returncode == 2, done.stderr[-2000:]
    assert "fusion/gaze message 541" in done.stderr
