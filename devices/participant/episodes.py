"""Planning one pick or place episode: what to look at when, where the hand goes, when to act.

An episode is planned backwards from its end: its duration is drawn first (so the durations follow
the paper's distribution), which fixes the trigger time; the hand is timed to arrive shortly before
it; the final look at the target is timed to start ``pick_look`` / ``place_look`` before it (eye
before hand, A1); and the time before that is filled with glances at the target, the related
pattern cell (A2), competitors, or a trending choice between candidate cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, TypeAlias

import numpy as np

from devices.participant.gaze import MS, Aim, GazePlanner, segment
from devices.participant.population import ParticipantParams
from runtime.messages import (
    GameObject,
    GameState,
    GazeSegment,
    HandleCommand,
    TipSegment,
    Vec2,
    Vec3,
)

S = 1_000_000_000
Command: TypeAlias = GazeSegment | TipSegment | HandleCommand
#: ``pick``: trigger only with the tip on a present piece; ``held``: only once the piece is held;
#: ``release``: only with the right orientation and the tip on the cell.
Gate: TypeAlias = Literal["", "pick", "held", "release"]


@dataclass(frozen=True)
class Scene:
    """What the participant sees of the game."""

    stock: dict[int, GameObject]
    cells: list[GameObject]
    by_id: dict[str, GameObject]

    @classmethod
    def from_state(cls, state: GameState) -> Scene:
        stock = {o.block_type: o for o in state.objects if o.kind == "stock"}
        cells = [o for o in state.objects if o.kind == "cell"]
        return cls(stock, cells, {o.id: o for o in state.objects})

    def open_cells(self, believed_done: set[str]) -> list[GameObject]:
        return [c for c in self.cells if not c.complete and c.id not in believed_done]


@dataclass
class Plan:
    """One planned episode: commands (``t_ns`` still 0) with their gates, and where it leaves off."""

    action: Literal["pick", "place"]
    target: GameObject
    action_ns: int
    commands: list[tuple[Command, Gate]]
    gaze_end: tuple[int, Vec2]
    tip_end: tuple[int, Vec3]
    dest: GameObject | None = None
    expected_orientation: int = 0
    intend_wrong: bool = False
    presses: int = 0
    no_look: bool = False
    notes: dict[str, float] = field(default_factory=dict)


def _lognormal_episode(rng: np.random.Generator, mean_s: float, sd_s: float, min_s: float) -> float:
    """A duration >= ``min_s`` whose mean and SD are ``mean_s`` and ``sd_s`` (shifted lognormal)."""
    m = max(0.2, mean_s - min_s)
    sigma2 = math.log(1.0 + (sd_s / m) ** 2)
    mu = math.log(m) - sigma2 / 2
    return min_s + math.exp(mu + math.sqrt(sigma2) * float(rng.standard_normal()))


class EpisodePlanner:
    """Plans episodes for one participant."""

    def __init__(self, params: ParticipantParams, rng: np.random.Generator, eye_mm: Vec3) -> None:
        self.p = params
        self.rng = rng
        self.gaze = GazePlanner(params, rng, eye_mm)

    # --- small draws ----------------------------------------------------------------------------

    def _look_ns(self, median_s: float, sigma: float, lo_s: float, hi_s: float) -> int:
        s = median_s * math.exp(sigma * float(self.rng.standard_normal()))
        return round(min(hi_s, max(lo_s, s)) * S)

    def _normal_ns(self, mean_s: float, sd_s: float, lo_s: float, hi_s: float) -> int:
        return round(min(hi_s, max(lo_s, float(self.rng.normal(mean_s, sd_s)))) * S)

    def reach_ns(self, a: Vec3, b: Vec3, width_mm: float) -> int:
        """A reach's duration by Fitts' law (also a correction's): :meth:`_reach_ns`."""
        return self._reach_ns(a, b, width_mm)

    def _reach_ns(self, a: Vec3, b: Vec3, width_mm: float) -> int:
        """Fitts' law: ``base + slope × log2(distance / width + 1)``."""
        bits = math.log2(math.dist(a[:2], b[:2]) / width_mm + 1.0)
        return round(max(self.p.reach_min_s, self.p.reach_base_s + self.p.reach_s_per_bit * bits) * S)

    def _tip_goal(self, obj: GameObject) -> Vec3:
        d = np.clip(self.rng.normal(0.0, self.p.aim_sd_mm, size=2), -0.25 * obj.size_mm, 0.25 * obj.size_mm)
        z = self.p.hover_z_mm * float(self.rng.uniform(0.7, 1.3))
        return (obj.x_mm + float(d[0]), obj.y_mm + float(d[1]), z)

    def _count(self) -> int:
        return int(self.rng.integers(round(self.p.competitor_min), round(self.p.competitor_max) + 1))

    def _pick_one(self, objects: list[GameObject]) -> GameObject:
        return objects[int(self.rng.integers(len(objects)))]

    def _chance(self, p: float) -> bool:
        """True with probability ``p``; draws nothing when ``p`` is 0 (a mechanism that is off
        leaves every other draw, and so the whole simulation, unchanged)."""
        return p > 0 and bool(self.rng.random() < p)

    def _search(self, distractors: list[GameObject]) -> list[Aim]:
        """Search fixations on distractors (dropped first when time is short)."""
        if self.p.search_fixations_mean <= 0 or not distractors:
            return []
        n = int(self.rng.poisson(self.p.search_fixations_mean))
        return [self.gaze.aim(self._pick_one(distractors), keep=0) for _ in range(n)]

    def _final_look(
        self, t_land: int, final: Aim, obj: GameObject, end_ns: int, rival: GameObject | None, act_ns: int
    ) -> list[GazeSegment]:
        """The dwell on ``obj`` from ``t_land`` to ``end_ns``; with ``p_late_revisit`` and a
        ``rival``, broken once before the action at ``act_ns`` by a glance at the rival (the
        paper's close competitors), leaving at least 150 ms after landing and returning by
        about 150 ms before the action."""
        g = self.gaze
        room = min(end_ns, act_ns) - t_land - 600 * MS  # 150 ms before, ~300 ms glance, 150 ms after
        if rival is None or room < 0 or not self._chance(self.p.p_late_revisit):
            return g.dwell(t_land, final.point_mm, obj, end_ns)
        leave = t_land + 150 * MS + round(float(self.rng.uniform(0.0, 1.0)) * room)
        segments = g.dwell(t_land, final.point_mm, obj, leave)
        here = segments[-1].to_mm if segments else final.point_mm
        glance = g.aim(rival)
        arrive = leave + g.saccade_ns(here, glance.point_mm)
        segments.append(segment(leave, arrive, here, glance.point_mm, rival.id))
        back_at = arrive + round(float(self.rng.uniform(120, 250)) * MS)
        again = g.aim(obj)
        landed = back_at + g.saccade_ns(glance.point_mm, again.point_mm)
        segments.append(segment(back_at, landed, glance.point_mm, again.point_mm, obj.id))
        return segments + g.dwell(landed, again.point_mm, obj, max(end_ns, landed + 100 * MS))

    def _reach(self, tip_from: Vec3, obj: GameObject, free_ns: int, act_ns: int) -> tuple[TipSegment, int]:
        """The tip's reach to ``obj``, ending shortly before ``act_ns``, and the action time (later
        than ``act_ns`` only if the hand cannot make it in time)."""
        goal = self._tip_goal(obj)
        mt = self._reach_ns(tip_from, goal, obj.size_mm)
        lead = round(float(self.rng.uniform(self.p.arrive_lead_min_s, self.p.arrive_lead_max_s)) * S)
        start = max(free_ns, act_ns - lead - mt)
        min_lead = round(self.p.arrive_lead_min_s * S)
        if start + mt + min_lead > act_ns:
            mt = max(round(self.p.reach_min_s * S), act_ns - min_lead - start)
            act_ns = max(act_ns, start + mt + min_lead)
        segment = TipSegment(
            t_ns=0, start_ns=start, end_ns=start + mt, from_mm=tip_from, to_mm=goal, target_id=obj.id
        )
        return segment, act_ns

    # --- pick ----------------------------------------------------------------------------------

    def pick(
        self,
        scene: Scene,
        episode_start_ns: int,
        hand_free_ns: int,
        gaze_from: tuple[int, Vec2],
        tip_from: tuple[int, Vec3],
        believed_done: set[str],
        returning_type: int | None = None,
        prefer_cell: str | None = None,
        retry: bool = False,
    ) -> Plan | None:
        """Plan the next pick; ``None`` when nothing needs picking."""
        open_cells = scene.open_cells(believed_done)
        needed = {c.block_type for c in open_cells}
        pieces = [
            o for t, o in sorted(scene.stock.items()) if t in needed and (o.present or t == returning_type)
        ]
        if not pieces:
            return None
        preferred = scene.by_id.get(prefer_cell) if prefer_cell else None
        if preferred is not None and preferred in open_cells and preferred.block_type in scene.stock:
            target = scene.stock[preferred.block_type]
            dest = preferred
        else:
            target = self._pick_one(pieces)
            dest = self._pick_one([c for c in open_cells if c.block_type == target.block_type])
        if retry:
            duration_s = self.p.retry_mean_s * math.exp(0.3 * float(self.rng.standard_normal()))
        else:
            duration_s = _lognormal_episode(self.rng, self.p.pick_mean_s, self.p.pick_sd_s, self.p.pick_min_s)
        act_ns = episode_start_ns + round(duration_s * S)
        tip, act_ns = self._reach(tip_from[1], target, max(hand_free_ns, tip_from[0]), act_ns)
        no_look = bool(self.rng.random() < self.p.p_no_look)
        distractors = _distractors(scene, open_cells, pieces)
        segments, gaze_end = self._pick_gaze(
            open_cells, pieces, target, dest, gaze_from, act_ns, no_look, distractors
        )
        commands: list[tuple[Command, Gate]] = [(s, "") for s in segments]
        commands.append((tip, ""))
        commands.append((HandleCommand(t_ns=0, at_ns=act_ns, kind="trigger_down"), "pick"))
        return Plan(
            "pick", target, act_ns, commands, gaze_end, (tip.end_ns, tip.to_mm), dest=dest, no_look=no_look
        )

    def _pick_gaze(
        self,
        open_cells: list[GameObject],
        pieces: list[GameObject],
        target: GameObject,
        dest: GameObject,
        gaze_from: tuple[int, Vec2],
        act_ns: int,
        no_look: bool,
        distractors: list[GameObject],
    ) -> tuple[list[GazeSegment], tuple[int, Vec2]]:
        p, g = self.p, self.gaze
        other_pieces = [o for o in pieces if o.id != target.id]
        other_cells = [c for c in open_cells if c.block_type != target.block_type] or open_cells
        competitors = other_pieces + other_cells
        aims: list[Aim] = []
        if no_look:
            final_obj = dest if self.rng.random() < 0.6 or not other_pieces else self._pick_one(other_pieces)
        else:
            final_obj = target
            if self.rng.random() < p.p_early_target:
                aims.append(g.aim(target, keep=2))
            if self.rng.random() < 0.5:
                aims.append(g.aim(dest, keep=2))
        for i in range(self._count()):
            at = int(self.rng.integers(len(aims) + 1))
            aims.insert(at, g.aim(self._pick_one(competitors), keep=6 if i == 0 else 3))
        if not no_look and self.rng.random() < p.p_planning:
            aims += [g.aim(target, 5), g.aim(dest, 5), g.aim(target, 4), g.aim(dest, 4)]
        for aim in self._search(distractors):
            aims.insert(int(self.rng.integers(len(aims) + 1)), aim)

        def filler() -> Aim:
            r = self.rng.random()
            if not no_look and r < 0.15:
                return g.aim(target)
            if r < 0.3:
                return g.aim(dest)
            if r < 0.55 and other_pieces:
                return g.aim(self._pick_one(other_pieces))
            return g.aim(self._pick_one(open_cells))

        look = self._look_ns(p.pick_look_median_s, p.pick_look_sigma, p.pick_look_min_s, p.pick_look_max_s)
        final = g.aim(final_obj, keep=9)
        t0, p0 = gaze_from
        segments, t_land = g.approach(t0, p0, aims, filler, 0, final, max(act_ns - look, t0))
        leave_ns = max(
            act_ns + self._normal_ns(p.after_pick_mean_s, p.after_pick_sd_s, 0.35, 1.2), t_land + 100 * MS
        )
        rival = _closest(final_obj, other_pieces)
        if no_look or not self._chance(p.p_leave_before_pick):
            segments += self._final_look(t_land, final, final_obj, leave_ns, rival, act_ns)
            return segments, (leave_ns, segments[-1].to_mm)
        # the eyes move on to where the piece will go (or the pattern) before the hand has it
        lead = self._look_ns(p.leave_before_pick_median_s, 0.5, 0.08, 0.9)
        depart = max(t_land + 150 * MS, act_ns - lead)
        segments += self._final_look(t_land, final, final_obj, depart, rival, depart)
        here = segments[-1].to_mm if len(segments) else final.point_mm
        nxt_obj = dest if self.rng.random() < 0.7 else self._pick_one(open_cells)
        nxt = g.aim(nxt_obj, keep=9)
        landed = depart + g.saccade_ns(here, nxt.point_mm)
        segments.append(segment(depart, landed, here, nxt.point_mm, nxt_obj.id))
        end = max(leave_ns, landed + 100 * MS)
        segments += g.dwell(landed, nxt.point_mm, nxt_obj, end)
        return segments, (end, segments[-1].to_mm)

    # --- place ---------------------------------------------------------------------------------

    def place(
        self,
        scene: Scene,
        pick: Plan,
        held_orientation: int,
        gaze_from: tuple[int, Vec2],
        tip_from: tuple[int, Vec3],
        believed_done: set[str],
    ) -> Plan | None:
        """Plan carrying the piece just picked (trigger at ``pick.action_ns``) to a cell."""
        p = self.p
        block_type = pick.target.block_type
        open_cells = scene.open_cells(believed_done)
        matching = [c for c in open_cells if c.block_type == block_type]
        if not matching:
            return None
        dest = pick.dest if pick.dest is not None and pick.dest in matching else self._pick_one(matching)
        held_ns = pick.action_ns + round(p.gripper_s * S)
        duration_s = _lognormal_episode(self.rng, p.place_mean_s, p.place_sd_s, p.place_min_s)
        act_ns = pick.action_ns + round(duration_s * S)
        needed = (dest.orientation - held_orientation) % 4
        wrong = bool(self.rng.random() < p.p_wrong_orientation)
        presses = needed
        if wrong:
            presses = needed + 1 if needed == 0 or self.rng.random() < 0.5 else needed - 1
        elif needed and self.rng.random() < p.p_extra_rotation:
            presses = needed + 4  # one too far, then on round
        commands: list[tuple[Command, Gate]] = []
        t = held_ns + round(p.rotate_first_s * float(self.rng.uniform(0.8, 1.2)) * S)
        for _ in range(presses):
            commands.append((HandleCommand(t_ns=0, at_ns=t, kind="rotate"), "held"))
            t += round(float(self.rng.uniform(p.rotate_interval_min_s, p.rotate_interval_max_s)) * S)
        if presses:
            act_ns = max(act_ns, t)
        free_ns = max(held_ns + round(p.hand_reaction_s * S), tip_from[0])
        tip, act_ns = self._reach(tip_from[1], dest, free_ns, act_ns)
        commands.append((tip, "held"))
        no_look = bool(self.rng.random() < p.p_no_look)
        segments, gaze_end = self._place_gaze(scene, open_cells, matching, dest, gaze_from, act_ns, no_look)
        commands = [(s, "") for s in segments] + commands
        commands.append((HandleCommand(t_ns=0, at_ns=act_ns, kind="trigger_up"), "release"))
        return Plan(
            "place",
            dest,
            act_ns,
            commands,
            gaze_end,
            (tip.end_ns, tip.to_mm),
            dest=dest,
            expected_orientation=(held_orientation + presses) % 4,
            intend_wrong=wrong,
            presses=presses,
            no_look=no_look,
        )

    def _place_gaze(
        self,
        scene: Scene,
        open_cells: list[GameObject],
        matching: list[GameObject],
        dest: GameObject,
        gaze_from: tuple[int, Vec2],
        act_ns: int,
        no_look: bool,
    ) -> tuple[list[GazeSegment], tuple[int, Vec2]]:
        p, g = self.p, self.gaze
        rivals = [c for c in matching if c.id != dest.id]
        others = [c for c in open_cells if c.block_type != dest.block_type]
        pieces = [o for o in scene.stock.values() if o.present]
        aims: list[Aim] = []
        n_glances = self._count()
        late = not no_look and bool(rivals) and self._chance(p.p_late_choice)
        if late:
            # the destination is chosen late: the matching cells are scanned first, in any order,
            # and the chosen one is looked at only in the final look
            scan = [rivals[int(k)] for k in self.rng.permutation(len(rivals))[: int(self.rng.integers(1, 4))]]
            aims += [g.aim(c, keep=8) for c in scan]
            n_glances -= len(scan)
        elif not no_look:
            aims.append(g.aim(dest, keep=8))
            if rivals and self.rng.random() < p.p_trending:
                order = self.rng.permutation(len(rivals))[: int(self.rng.integers(1, 3))]
                for i, k in enumerate(order):
                    aims.append(g.aim(rivals[int(k)], keep=5))
                    aims += [g.aim(dest, keep=5) for _ in range(i + 1)]
                n_glances -= len(order)
        pool = rivals + others or open_cells
        for i in range(max(0, n_glances)):
            at = 1 + int(self.rng.integers(len(aims))) if aims else 0
            aims.insert(at, g.aim(self._pick_one(pool), keep=6 if i == 0 else 3))
        for aim in self._search(_distractors(scene, open_cells, [])):
            aims.insert(int(self.rng.integers(len(aims) + 1)), aim)
        if no_look:
            final_obj = self._pick_one(pieces) if pieces and self.rng.random() < 0.5 else self._pick_one(pool)
        else:
            final_obj = dest

        def filler() -> Aim:
            r = self.rng.random()
            if not no_look and not late and r < 0.35:
                return g.aim(dest)
            if r < 0.65 or not pieces:
                return g.aim(self._pick_one(open_cells))
            return g.aim(self._pick_one(pieces))

        look = self._look_ns(
            p.place_look_median_s, p.place_look_sigma, p.place_look_min_s, p.place_look_max_s
        )
        if late:  # decided late, looked at late (assumed: about half the usual final look)
            look = round(look * float(self.rng.uniform(0.4, 0.7)))
        final = g.aim(final_obj, keep=9)
        t0, p0 = gaze_from
        filler_at = 0 if no_look else 1  # the first look after the pick goes to the destination
        segments, t_land = g.approach(t0, p0, aims, filler, filler_at, final, max(act_ns - look, t0))
        leave_ns = max(
            act_ns + self._normal_ns(p.after_place_mean_s, p.after_place_sd_s, 0.15, 1.0), t_land + 100 * MS
        )
        rival = None if no_look else _closest(dest, rivals or others)
        segments += self._final_look(t_land, final, final_obj, leave_ns, rival, act_ns)
        return segments, (leave_ns, segments[-1].to_mm)


def _closest(obj: GameObject, others: list[GameObject]) -> GameObject | None:
    """The object of ``others`` nearest to ``obj`` (its closest competitor), None if there is none."""
    rest = [o for o in others if o.id != obj.id]
    return min(rest, key=lambda o: math.hypot(o.x_mm - obj.x_mm, o.y_mm - obj.y_mm)) if rest else None


def _distractors(scene: Scene, open_cells: list[GameObject], pieces: list[GameObject]) -> list[GameObject]:
    """What a search may land on that is no candidate of the action: the cells already built and the
    stock pieces of which no cell is open (a place's ``pieces`` is empty: every stock piece)."""
    candidates = {o.id for o in open_cells} | {o.id for o in pieces}
    done = [c for c in scene.cells if c.id not in candidates]
    return done + [o for o in scene.stock.values() if o.id not in candidates]
