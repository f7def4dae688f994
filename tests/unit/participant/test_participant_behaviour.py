"""The simulated participant against the real game engine: does it behave as the paper's people did?

Every statistic is measured from what the participant published (segments and handle commands) and
what the game reported (events), never from the participant's internals.
"""

from __future__ import annotations

import itertools
import statistics
from dataclasses import dataclass

import numpy as np
from participant_session import MS, S, TrialRun, play_trial

from devices.participant.model import Population, SimulatedParticipant
from game.engine import BlockCopyGame
from game.params import GameParams
from runtime.messages import GazeSegment

PAPER_PICK_S = (3.61, 1.36)
PAPER_PLACE_S = (4.65, 1.34)


@dataclass(frozen=True)
class Episode:
    kind: str
    start_ns: int
    action_ns: int
    target_id: str
    block_type: int


def episodes(run: TrialRun) -> list[Episode]:
    """Pick episodes from the previous place / mismatch / trial start to the pick; place episodes
    from the pick to the place (the paper's definition; mismatched attempts are not places)."""
    out: list[Episode] = []
    start = 0
    for e in run.events:
        if e.kind in ("trial_start", "mismatch"):
            start = e.t_ns
        elif e.kind in ("pick", "place"):
            assert e.object_id is not None and e.block_type is not None
            out.append(Episode(e.kind, start, e.t_ns, e.object_id, e.block_type))
            start = e.t_ns
    return out


def looks(gaze: list[GazeSegment], a_ns: int, b_ns: int) -> list[tuple[str | None, int]]:
    """Runs of consecutive fixations on one object landing in [a, b): (object, landing time)."""
    out: list[tuple[str | None, int]] = []
    for s in gaze:
        if a_ns <= s.end_ns < b_ns and (not out or out[-1][0] != s.target_id):
            out.append((s.target_id, s.end_ns))
    return out


def final_look_s(run: TrialRun, ep: Episode) -> float | None:
    """How long before the action the last look at its target began (None: not looking at it)."""
    runs = looks(run.gaze, ep.start_ns, ep.action_ns)
    if not runs or runs[-1][0] != ep.target_id:
        return None
    return (ep.action_ns - runs[-1][1]) / S


def all_episodes(runs: list[TrialRun], kind: str) -> list[tuple[TrialRun, Episode]]:
    return [(r, e) for r in runs for e in episodes(r) if e.kind == kind]


def test_every_trial_completes_with_commands_ahead_of_time(sixteen_people: list[TrialRun]) -> None:
    assert all(r.finished for r in sixteen_people)
    assert sum(r.early_violations for r in sixteen_people) == 0
    for r in sixteen_people:
        assert sum(e.kind == "place" for e in r.events) == GameParams().to_place


def test_episode_durations_follow_the_paper(sixteen_people: list[TrialRun]) -> None:
    for kind, (mean_s, sd_s) in (("pick", PAPER_PICK_S), ("place", PAPER_PLACE_S)):
        d = [(e.action_ns - e.start_ns) / S for _, e in all_episodes(sixteen_people, kind)]
        assert abs(statistics.mean(d) - mean_s) < 0.1 * mean_s, (kind, statistics.mean(d))
        assert abs(statistics.stdev(d) - sd_s) < 0.2 * sd_s, (kind, statistics.stdev(d))
        assert min(d) > 1.3, (kind, min(d))  # the gripper alone takes 1.3 s


def test_fixation_durations_have_a_median_near_250_ms(sixteen_people: list[TrialRun]) -> None:
    fix_ms = [(b.start_ns - a.end_ns) / MS for r in sixteen_people for a, b in itertools.pairwise(r.gaze)]
    assert 200 <= statistics.median(fix_ms) <= 300
    assert min(fix_ms) > 40
    assert np.percentile(fix_ms, 90) > 1.4 * statistics.median(fix_ms)  # right-skewed


def test_saccades_follow_the_main_sequence(sixteen_people: list[TrialRun]) -> None:
    eye = np.array([442.8, 299.0, 650.0])  # the participant's default eye position
    for s in sixteen_people[0].gaze:
        a = np.array([*s.from_mm, 0.0]) - eye
        b = np.array([*s.to_mm, 0.0]) - eye
        amp = np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))
        dur_ms = (s.end_ns - s.start_ns) / MS
        assert 17 + 1.8 * amp - 1 <= dur_ms <= 25 + 2.6 * amp + 1, (amp, dur_ms)


def test_gaze_never_jumps_between_75_hz_samples(sixteen_people: list[TrialRun]) -> None:
    run = sixteen_people[0]
    track, segs = run.gaze_track, run.gaze
    for a, b in itertools.pairwise(segs):  # each saccade leaves from where the gaze is
        assert b.from_mm == a.to_mm and b.start_ns >= a.end_ns
    starts = [s.start_ns for s in segs]
    ts = np.arange(segs[0].start_ns - 100 * MS, segs[-1].end_ns + 100 * MS, round(S / 75))
    points = np.array([track.at(int(t)) for t in ts])
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    for k, step in enumerate(steps):
        t1, t2 = int(ts[k]), int(ts[k + 1])
        i = max(0, int(np.searchsorted(starts, t1, side="right")) - 1)
        moving = [s for s in segs[i : i + 3] if s.start_ns < t2 and s.end_ns > t1]
        if not moving:
            assert step == 0.0, (t1, step)
            continue
        peak_mm_per_ns = max(
            1.875 * np.hypot(*np.subtract(s.to_mm, s.from_mm)) / (s.end_ns - s.start_ns) for s in moving
        )
        assert step <= peak_mm_per_ns * (t2 - t1) + 1e-6, (t1, step)


def test_eye_leads_the_hand(sixteen_people: list[TrialRun]) -> None:
    picks = [final_look_s(r, e) for r, e in all_episodes(sixteen_people, "pick")]
    places = [final_look_s(r, e) for r, e in all_episodes(sixteen_people, "place")]
    pick_s = [x for x in picks if x is not None]
    place_s = [x for x in places if x is not None]
    assert 0.4 <= statistics.median(pick_s) <= 0.8, statistics.median(pick_s)
    assert 1.0 <= statistics.median(place_s) <= 1.5, statistics.median(place_s)
    assert min(pick_s) >= 0.15 and np.percentile(pick_s, 95) <= 1.6


def test_first_look_at_the_destination_follows_the_pick(sixteen_people: list[TrialRun]) -> None:
    delays = []
    for r in sixteen_people:
        eps = episodes(r)
        for pick, place in itertools.pairwise(eps):
            if pick.kind == "pick" and place.kind == "place":
                runs = looks(r.gaze, pick.action_ns, place.action_ns)
                first = next((t for target, t in runs if target == place.target_id), None)
                if first is not None:
                    delays.append((first - pick.action_ns) / S)
    assert 0.55 <= statistics.median(delays) <= 0.8, statistics.median(delays)


def test_planning_glances_competitors_and_missing_looks(sixteen_people: list[TrialRun]) -> None:
    back_and_forth = no_look = competitors = n = 0
    for r in sixteen_people:
        for ep in episodes(r):
            runs = [t for t, _ in looks(r.gaze, ep.start_ns, ep.action_ns)]
            n += 1
            no_look += ep.target_id not in runs
            competitors += sum(t != ep.target_id for t in runs) >= 1
            if ep.kind == "pick":
                same_type = {
                    t for t in runs if t and t.startswith("cell/") and r.block_types[t] == ep.block_type
                }
                triples = zip(runs, runs[1:], runs[2:], strict=False)
                back_and_forth += any(a == c == ep.target_id and b in same_type for a, b, c in triples)
    n_picks = n / 2
    assert 0.25 <= back_and_forth / n_picks <= 0.55, back_and_forth / n_picks
    assert 0.04 <= no_look / n <= 0.12, no_look / n
    assert competitors / n > 0.9


def test_trending_choice_between_candidate_cells(sixteen_people: list[TrialRun]) -> None:
    trending = growing = 0
    for r in sixteen_people:
        for ep in episodes(r):
            if ep.kind != "place":
                continue
            gaze = [s for s in r.gaze if ep.start_ns <= s.end_ns < ep.action_ns]
            runs = looks(gaze, ep.start_ns, ep.action_ns)
            rivals = [
                t
                for t, _ in runs
                if t != ep.target_id and t and t.startswith("cell/") and r.block_types[t] == ep.block_type
            ]
            chosen = [i for i, (t, _) in enumerate(runs) if t == ep.target_id]
            if rivals and len(chosen) >= 3:
                trending += 1
                dwell = [
                    sum(
                        1
                        for s in gaze
                        if s.target_id == ep.target_id
                        and runs[i][1] <= s.end_ns < (runs[i + 1][1] if i + 1 < len(runs) else ep.action_ns)
                    )
                    for i in chosen
                ]
                growing += dwell[-1] >= dwell[0]
    assert trending >= 20
    assert growing / trending > 0.7


def test_people_err_sometimes(sixteen_people: list[TrialRun]) -> None:
    mismatches = sum(e.kind == "mismatch" for r in sixteen_people for e in r.events)
    rotations = [sum(h.kind == "rotate" for h in r.handles) for r in sixteen_people]
    assert 2 <= mismatches <= 30
    extra = 0
    for r in sixteen_people:
        presses = [h for h in r.handles if h.kind in ("rotate", "trigger_up")]
        count = 0
        for h in presses:
            if h.kind == "rotate":
                count += 1
            else:
                extra += count >= 4
                count = 0
    assert extra >= 2 and sum(rotations) > 300


def test_people_differ_and_seeds_repeat() -> None:
    population = Population.named("default")
    params = GameParams()

    def one(person: int) -> TrialRun:
        traits = population.draw(np.random.default_rng([person, 1]))
        p = SimulatedParticipant(traits, person, params.screen_width_mm, params.screen_height_mm)
        return play_trial(p, BlockCopyGame(params, seed=3), S, person)

    a, b, c = one(0), one(0), one(1)
    assert a.gaze == b.gaze and a.handles == b.handles
    assert a.gaze != c.gaze


def test_irregular_and_fast_game_states_keep_every_rule() -> None:
    """States at 60 Hz with random gaps from 5 to 33 ms: still ahead of time, continuous, complete."""
    population = Population.named("default")
    params = GameParams()
    traits = population.draw(np.random.default_rng([7, 1]))
    p = SimulatedParticipant(traits, 7, params.screen_width_mm, params.screen_height_mm)
    rng = np.random.default_rng(0)
    gaps = (int(g) for g in iter(lambda: rng.integers(5 * MS, 33 * MS), None))
    run = play_trial(p, BlockCopyGame(params, seed=11), S, 7, state_gaps_ns=gaps)
    assert run.finished and run.early_violations == 0
    for a, b in itertools.pairwise(run.gaze):
        assert b.from_mm == a.to_mm and b.start_ns >= a.end_ns
    for ta, tb in itertools.pairwise(run.tips):
        assert tb.from_mm == ta.to_mm and tb.start_ns >= ta.end_ns


def test_a_lost_trigger_pull_or_rotate_press_is_noticed_and_made_good() -> None:
    population = Population.named("default")
    params = GameParams()
    traits = population.draw(np.random.default_rng([3, 1]))
    p = SimulatedParticipant(traits, 3, params.screen_width_mm, params.screen_height_mm)
    run = play_trial(p, BlockCopyGame(params, seed=5), S, 3, lose={"trigger_down": 2, "rotate": 3})
    assert run.finished
    assert p.counters["failed_picks"] == 2
    assert p.counters["rotate_corrections"] >= 1


def test_a_late_picture_of_the_game_is_not_taken_for_a_failed_pick() -> None:
    """On a loaded machine the states arrive late: 0.8 s here, more than the 0.6 s after the
    gripper closes that a pick is given to show. The trial completes, and no pick counts as failed."""
    population = Population.named("default")
    params = GameParams()
    traits = population.draw(np.random.default_rng([4, 1]))
    p = SimulatedParticipant(traits, 4, params.screen_width_mm, params.screen_height_mm)
    run = play_trial(p, BlockCopyGame(params, seed=6), S, 4, state_delay_ns=800 * MS)
    assert run.finished
    assert p.counters["failed_picks"] == 0


def test_a_plan_that_cannot_progress_is_given_up() -> None:
    """A lost release leaves the piece in the gripper while the plan goes on to the next pick,
    whose trigger waits for an open gripper that never comes: no progress, so after STALL_NS the
    participant lets go and plans again from what the game shows."""
    population = Population.named("default")
    params = GameParams()
    traits = population.draw(np.random.default_rng([3, 1]))
    p = SimulatedParticipant(traits, 3, params.screen_width_mm, params.screen_height_mm)
    run = play_trial(p, BlockCopyGame(params, seed=5), S, 3, lose={"trigger_up": 1}, max_s=600)
    assert run.finished
    assert p.counters["stall_replans"] >= 1
