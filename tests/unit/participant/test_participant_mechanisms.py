"""Each behaviour of real gaze the first profile lacked (issue 15), switched on alone: the statistic
it stands for moves the documented way (docs/participant-model.md, "What real gaze adds"), and with
every mechanism off the participant is the one it was (the default profile is unchanged)."""

from __future__ import annotations

import dataclasses
import itertools
import statistics
from functools import cache

import numpy as np
import pytest
from participant_session import MS, S, TrialRun, play_people
from test_participant_behaviour import episodes, looks
from test_participant_devices import EYE_MM, ROBOT, SCREEN, angle_deg, wandering_gaze

from devices.participant.model import Population
from devices.participant.population import OPTIONAL, Dist
from devices.participant.tracks import GazeTrack, TipTrack
from devices.simulated import SimulatedEyeTracker, SimulatedMocap, TrackerFaults
from runtime.geometry import gaze_on_screen
from runtime.messages import GazeSegment, TipSegment

PEOPLE = 12


@cache
def runs_with(**traits: float) -> list[TrialRun]:
    """``PEOPLE`` people x 1 trial of the default population with ``traits`` set for everyone."""
    base = Population.named("default")
    population = Population({**base.traits, **{k: Dist(v) for k, v in traits.items()}}, "test")
    return play_people(PEOPLE, 1, population=population)


def off() -> list[TrialRun]:
    return runs_with()


def gaze_target_at(gaze: list[GazeSegment], t_ns: int) -> str | None:
    """What the gaze rests on (or flies to) at ``t_ns``: the newest segment started by then."""
    started = [s for s in gaze if s.start_ns <= t_ns]
    return max(started, key=lambda s: s.start_ns).target_id if started else None


def on_target_at_action(runs: list[TrialRun], kind: str) -> float:
    hits = [
        gaze_target_at(r.gaze, e.action_ns) == e.target_id
        for r in runs
        for e in episodes(r)
        if e.kind == kind
    ]
    return float(np.mean(hits))


def test_every_new_trait_is_optional_and_off_by_default() -> None:
    traits = Population.named("default").draw_for(3)
    assert OPTIONAL and all(getattr(traits, name) == 0.0 for name in OPTIONAL)


def test_the_gaze_leaves_the_piece_before_the_grasp() -> None:
    before = on_target_at_action(off(), "pick")
    runs = runs_with(p_leave_before_pick=0.6, leave_before_pick_median_s=0.3)
    after = on_target_at_action(runs, "pick")
    assert before > 0.85 and after < before - 0.3, (before, after)
    # it goes mostly to the piece's destination (A2), which then gets the first look of the place
    dest = []
    for r in runs:
        for pick, place in itertools.pairwise(episodes(r)):
            if pick.kind == "pick" and place.kind == "place":
                target = gaze_target_at(r.gaze, pick.action_ns)
                if target != pick.target_id and target is not None:
                    dest.append(target == place.target_id)
    assert np.mean(dest) > 0.5


def _triples(xs: list[str | None]) -> zip[tuple[str | None, str | None, str | None]]:
    return zip(xs, xs[1:], xs[2:], strict=False)


def _revisits(runs: list[TrialRun], kind: str) -> float:
    """Share of final looks (the last 1 s) that go target -> something else -> target."""
    n = k = 0
    for r in runs:
        for e in episodes(r):
            if e.kind != kind:
                continue
            targets = [t for t, _ in looks(r.gaze, e.action_ns - S, e.action_ns + 1)]
            n += 1
            k += any(a == c == e.target_id and b != e.target_id for a, b, c in _triples(targets))
    return k / n


@pytest.mark.parametrize("kind", ["pick", "place"])
def test_a_close_competitor_is_revisited_inside_the_final_look(kind: str) -> None:
    before, after = _revisits(off(), kind), _revisits(runs_with(p_late_revisit=0.5), kind)
    assert after > before + 0.2, (before, after)


def _on_built_cells(runs: list[TrialRun]) -> float:
    """Share of landings on a cell already built (placed before the landing): no candidate of
    anything, so only a search lands there."""
    n = k = 0
    for r in runs:
        built = {e.object_id: e.t_ns for e in r.events if e.kind == "place" and e.object_id}
        for s in r.gaze:
            n += 1
            k += s.target_id in built and built[s.target_id] < s.start_ns
    return k / n


def test_search_fixations_on_distractors() -> None:
    before, after = _on_built_cells(off()), _on_built_cells(runs_with(search_fixations_mean=2.0))
    assert after > before + 0.03, (before, after)


def _corrections(runs: list[TrialRun]) -> float:
    """Share of landings followed within 200 ms by a short saccade to the same object."""
    n = k = 0
    for r in runs:
        for a, b in itertools.pairwise(r.gaze):
            n += 1
            k += (
                a.target_id == b.target_id
                and b.start_ns - a.end_ns <= 160 * MS
                and b.start_ns >= a.end_ns + 90 * MS
            )
    return k / n


def test_saccades_undershoot_and_are_corrected() -> None:
    before, after = _corrections(off()), _corrections(runs_with(p_undershoot=0.6))
    assert after > before + 0.05, (before, after)
    # the corrective saccade is short: it covers the 5-15 % left of the primary one
    runs = runs_with(p_undershoot=0.6)
    ratios = []
    for r in runs:
        for a, b in itertools.pairwise(r.gaze):
            if a.target_id == b.target_id and 90 * MS <= b.start_ns - a.end_ns <= 160 * MS:
                first = np.hypot(a.to_mm[0] - a.from_mm[0], a.to_mm[1] - a.from_mm[1])
                second = np.hypot(b.to_mm[0] - b.from_mm[0], b.to_mm[1] - b.from_mm[1])
                if first > 50:
                    ratios.append(second / first)
    assert ratios and statistics.median(ratios) < 0.25


def _first_destination_look_s(runs: list[TrialRun]) -> float:
    delays = []
    for r in runs:
        for pick, place in itertools.pairwise(episodes(r)):
            if pick.kind == "pick" and place.kind == "place":
                first = next(
                    (
                        t
                        for target, t in looks(r.gaze, pick.action_ns, place.action_ns)
                        if target == place.target_id
                    ),
                    None,
                )
                if first is not None:
                    delays.append((first - pick.action_ns) / S)
    return statistics.median(delays)


def test_a_destination_chosen_late_is_looked_at_late() -> None:
    before, after = _first_destination_look_s(off()), _first_destination_look_s(runs_with(p_late_choice=0.8))
    assert after > before + 0.5, (before, after)


def _tracker_errors(faults: TrackerFaults, points: list[tuple[float, float]], t_ns: int) -> list[float]:
    tracker = SimulatedEyeTracker(SCREEN, ROBOT, EYE_MM, faults, seed=3)
    tracker.start_trial(1, 0)
    mocap = SimulatedMocap(SCREEN, ROBOT, seed=3)
    tip = TipTrack()
    tip.add(
        TipSegment(t_ns=0, start_ns=0, end_ns=1, from_mm=(440.0, 400.0, 200.0), to_mm=(440.0, 400.0, 200.0))
    )
    out = []
    for x, y in points:
        gaze = GazeTrack(keep_ns=1 << 62)
        gaze.add(GazeSegment(t_ns=0, start_ns=0, end_ns=1, from_mm=(x, y), to_mm=(x, y)))
        pose = mocap.true_pose(tip, t_ns)
        origin, direction, valid, _ = tracker.sample(gaze, pose, t_ns)
        assert valid and origin is not None and direction is not None
        hit = gaze_on_screen(SCREEN, ROBOT, pose, np.array(origin), np.array(direction))
        assert hit is not None
        eye = tracker.eye_mm(t_ns)
        out.append(angle_deg(hit[0] - eye, np.array([x, y, 0.0]) - eye))
    return out


QUIET = TrackerFaults.none()


def test_the_offset_grows_towards_the_screens_edges() -> None:
    centre = (SCREEN.width_mm / 2, SCREEN.height_mm / 2)
    corners = [
        (20.0, 20.0),
        (SCREEN.width_mm - 20, 20.0),
        (20.0, SCREEN.height_mm - 20),
        (SCREEN.width_mm - 20, SCREEN.height_mm - 20),
    ]
    flat = _tracker_errors(QUIET, [centre, *corners], S)
    assert max(flat) < 1e-6
    graded = _tracker_errors(dataclasses.replace(QUIET, offset_gradient_deg=1.0), [centre, *corners], S)
    assert graded[0] < 1e-6 and min(graded[1:]) > 0.2 and max(graded[1:]) < 3.0, graded


def test_the_offset_drifts_within_a_trial() -> None:
    drifting = dataclasses.replace(QUIET, drift_deg_per_min=0.5)
    centre = [(SCREEN.width_mm / 2, SCREEN.height_mm / 2)]
    at_start = _tracker_errors(drifting, centre, 0)[0]
    later = [_tracker_errors(drifting, centre, k * 30 * S)[0] for k in range(1, 9)]
    assert at_start < 1e-6 and 0.1 < float(np.median(later)) < 2.0, later


def test_a_fast_reach_loses_the_eyes() -> None:
    faults = dataclasses.replace(QUIET, reach_loss_speed_mm_s=500.0)
    tracker = SimulatedEyeTracker(SCREEN, ROBOT, EYE_MM, faults, seed=1)
    mocap = SimulatedMocap(SCREEN, ROBOT, seed=1)
    tip = TipTrack()  # a 400 mm reach in 0.5 s (peak ~1500 mm/s), then rest
    tip.add(
        TipSegment(
            t_ns=0, start_ns=S, end_ns=S + 500 * MS, from_mm=(100.0, 250.0, 30.0), to_mm=(500.0, 250.0, 30.0)
        )
    )
    gaze = wandering_gaze(4)
    ts = range(0, 3 * S, round(S / 75))
    valid = np.array([tracker.sample(gaze, mocap.true_pose(tip, t), t)[2] for t in ts])
    t = np.array(ts)
    reaching = (t > S + 150 * MS) & (t < S + 350 * MS)
    still = (t < S) | (t > S + 600 * MS)
    assert not valid[reaching].any() and valid[still].all()
    # the batch path decides the same samples
    again = SimulatedEyeTracker(SCREEN, ROBOT, EYE_MM, faults, seed=1)
    rot, trans = SimulatedMocap(SCREEN, ROBOT, seed=1).true_poses_many(tip, t)
    many = np.concatenate(
        [
            again.sample_many(gaze, rot[k : k + 60], trans[k : k + 60], t[k : k + 60])[2]
            for k in range(0, len(t), 60)
        ]
    )
    assert (many == valid).all()
