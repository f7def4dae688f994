"""The live predictor's state: each object's recent gaze distances and the current task context.

:class:`LivePredictor` is pure (no bus): the role feeds it game states and gaze samples in arrival
order, and it returns the prediction for each gaze sample. The features are the offline ones: the
same candidate rules (:class:`~predictor.candidates.BlockCopyRules`), the same rows and fitted
pipeline (:class:`~predictor.online.OnlineScorer`); only the distance history is kept incrementally,
in ring buffers, instead of being read from a recording.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from predictor.candidates import BlockCopyRules
from predictor.online import OnlineScorer
from predictor.series import FloatArray, grid_ns
from runtime.messages import Candidate, GameState, IntentPrediction, ScreenGaze


@dataclass
class DistanceRings:
    """The gaze distances (mm) to every object at the newest ``window`` grid points, oldest first;
    NaN in gaps. Grid point ``k`` of the trial is written once it is known and again when a newer
    sample changes it (:class:`GazeGrid`); points never written are gaps."""

    window: int
    ids: tuple[str, ...] = ()
    _buf: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    #: grid points written so far (the newest is ``count - 1``)
    count: int = 0

    def reset(self, ids: tuple[str, ...]) -> None:
        self.ids = ids
        self._buf = np.full((len(ids), self.window), np.nan)
        self.count = 0

    def write(self, k: int, distances: FloatArray) -> None:
        """Grid point ``k``'s distances: a newer point than any (the points skipped become gaps),
        or one of the newest ``window`` again."""
        if k >= self.count:
            skipped = min(k - self.count, self.window)
            for j in range(self.count, self.count + skipped):
                self._buf[:, j % self.window] = np.nan
            self.count = k + 1
        elif k <= self.count - 1 - self.window:
            return  # out of the window already
        self._buf[:, k % self.window] = distances

    def windows(self) -> dict[str, FloatArray]:
        ordered = np.roll(self._buf, -(self.count % self.window), axis=1)
        return {oid: ordered[i] for i, oid in enumerate(self.ids)}


class GazeGrid:
    """The gaze on the offline pipeline's grid, point by point as the samples come.

    The offline pipeline (:func:`predictor.dataset.load_trial`) puts a trial's gaze on a grid at
    ``rate_hz`` from its first sample (:func:`~predictor.series.grid_ns`) and interpolates each
    point (:func:`~predictor.series.resample`): between the valid samples around it when they are
    at most 1.5 periods apart, else the nearest valid sample within half a period, else a gap.
    Here each sample gives the points up to the one nearest it (what a prediction at that sample
    ends its window with) and the recent points it changes: the newest point can lie after the
    sample, and is made again, interpolated, when the next sample comes. So every point ends as
    the offline one, and the newest is the best the samples so far allow.
    """

    def __init__(self, rate_hz: float, window: int) -> None:
        self.step_ns = 1e9 / rate_hz
        #: the points a sample makes reach back at most this many (older ones would be out of
        #: the window: a silence, or a jump of the clock, costs no more than a window)
        self.window = window
        grid = grid_ns(0, 1_000_000_000, rate_hz)
        self.close_ns = float(np.median(np.diff(grid))) / 2  # resample's half grid period
        self.gap_ns = 1.5 * self.step_ns  # resample's 1.5 sample periods (the nominal one here)
        #: samples ignored for being no newer than the one before (the stream is time-ordered)
        self.out_of_order = 0
        self.reset()

    def reset(self) -> None:
        self.anchor_ns: int | None = None
        self.next_k = 0
        self.last_ns: int | None = None
        self._valid: deque[tuple[int, float, float]] = deque()

    def point_ns(self, k: int) -> int:
        assert self.anchor_ns is not None
        return self.anchor_ns + round(k * self.step_ns)

    def add(self, gaze: ScreenGaze) -> list[tuple[int, int, tuple[float, float] | None]]:
        """Take in one sample (in time order: an older one than the last is ignored); the grid
        points it makes or changes, oldest first, as ``(k, t_ns, (x, y) or None for a gap)``."""
        t = gaze.t_ns
        if self.last_ns is not None and t <= self.last_ns:
            self.out_of_order += 1
            return []
        self.last_ns = t
        if self.anchor_ns is None:
            self.anchor_ns = t
        # the newest point: the one nearest the sample
        hi = int((t - self.anchor_ns) / self.step_ns) + 1
        while hi > 0 and self.point_ns(hi) > t + self.close_ns:
            hi -= 1
        lo = self.next_k
        if gaze.valid and gaze.x_mm is not None and gaze.y_mm is not None:
            # A valid sample changes the points made since the last valid one that it can reach:
            # as the end of their interpolation, or as the nearest sample. An invalid one changes
            # none: resample uses only the valid samples.
            last_valid = self._valid[-1][0] if self._valid else -1
            reach = t - self.gap_ns - self.close_ns
            while lo > 0 and (g := self.point_ns(lo - 1)) > last_valid and g >= reach:
                lo -= 1
            self._valid.append((t, gaze.x_mm, gaze.y_mm))
        while self._valid and self._valid[0][0] < t - 4 * self.step_ns:
            self._valid.popleft()
        lo = max(lo, hi - self.window + 1)
        out = [(k, g, self._value(g)) for k in range(lo, hi + 1) for g in (self.point_ns(k),)]
        self.next_k = max(self.next_k, hi + 1)
        return out

    def _value(self, g: int) -> tuple[float, float] | None:
        valid = self._valid
        j = 0
        while j < len(valid) and valid[j][0] < g:
            j += 1
        if 1 <= j < len(valid):
            (t0, x0, y0), (t1, x1, y1) = valid[j - 1], valid[j]
            span = t1 - t0
            if span <= self.gap_ns:
                frac = min(max((g - t0) / max(span, 1), 0.0), 1.0)
                return x0 + (x1 - x0) * frac, y0 + (y1 - y0) * frac
        near = [v for v in (valid[j - 1] if j >= 1 else None, valid[j] if j < len(valid) else None) if v]
        if not near:
            return None
        # the closer of the two; the later one on a tie (resample's choice)
        best = near[0] if len(near) == 1 or abs(near[0][0] - g) < abs(near[1][0] - g) else near[1]
        return (best[1], best[2]) if abs(best[0] - g) <= self.close_ns else None


class LivePredictor:
    """Predicts, at every gaze sample, the next pick (gripper empty) or place (piece held).

    Each gaze sample is paired with the newest game state taken at or before it (by ``t_ns``), as
    the offline pipeline does, so a late gaze stream does not see a newer context than it should.

    The distance history holds what the trial's recording holds, on the offline grid
    (:class:`GazeGrid`): every gaze sample of the trial, also those before the game runs and
    before its objects come (each grid point is paired with the state of its time once the objects
    come, as the offline grid pairs it), gaps where samples were lost, and nothing of the trial
    before (a new trial starts an empty history).
    """

    #: Game states kept to pair late gaze samples with (seconds of session time).
    STATE_HISTORY_NS = 2_000_000_000
    #: A gaze sample this much older than the newest is a restarted clock (or the newest was a
    #: glitch): the history starts again from it, rather than leave every later sample out.
    CLOCK_BACK_NS = 1_000_000_000

    def __init__(self, scorers: Mapping[str, OnlineScorer], rules: BlockCopyRules | None = None):
        self.scorers = dict(scorers)
        self.rules = rules or BlockCopyRules()
        params = next(iter(self.scorers.values())).params
        self.rings = DistanceRings(params.window)
        self.grid = GazeGrid(params.rate_hz, params.window)
        #: times the gaze clock went back by more than CLOCK_BACK_NS (a new history each time)
        self.clock_restarts = 0
        self.states: deque[GameState] = deque()
        self._trial: int | None = None
        self._rings_key: tuple[int, tuple[str, ...]] | None = None
        # states without objects (the game starting), kept across the trial change they come
        # before: a grid point of their time has no distances
        self._objectless: deque[GameState] = deque(maxlen=16)
        # gaze samples that came before the trial's objects did: the recording keeps them
        self._early: deque[ScreenGaze] = deque(maxlen=params.window)
        self._centres: dict[tuple[int, int, tuple[str, ...]], FloatArray] = {}

    @property
    def state(self) -> GameState | None:
        return self.states[-1] if self.states else None

    def on_state(self, state: GameState) -> None:
        if not state.objects:
            self._objectless.append(state)
        if state.trial != self._trial:
            self.states.clear()
            self._trial = state.trial
        self.states.append(state)
        while self.states and state.t_ns - self.states[0].t_ns > self.STATE_HISTORY_NS:
            self.states.popleft()

    def state_at(self, t_ns: int) -> GameState | None:
        """The newest state at or before ``t_ns`` (the oldest kept if all are newer)."""
        for state in reversed(self.states):
            if state.t_ns <= t_ns:
                return state
        return self.states[0] if self.states else None

    def _state_for(self, t_ns: int, fallback: GameState) -> GameState:
        """The state a grid point's distances are taken in: the newest at or before it, of this
        trial's or the object-less ones before it; with none, the oldest known (the offline grid
        gives a point before every state the first state's objects)."""
        best = None
        for kept in (self.states, self._objectless):
            for state in reversed(kept):
                if state.t_ns <= t_ns:
                    if best is None or state.t_ns > best.t_ns:
                        best = state
                    break
        if best is not None:
            return best
        oldest = [kept[0] for kept in (self.states, self._objectless) if kept]
        return min(oldest, key=lambda s: s.t_ns) if oldest else fallback

    def _take(self, gaze: ScreenGaze, ids: tuple[str, ...], fallback: GameState) -> None:
        last = self.grid.last_ns
        if last is not None and gaze.t_ns < last - self.CLOCK_BACK_NS:
            self.clock_restarts += 1
            self.grid.reset()
            self.rings.reset(ids)
        for k, t_ns, xy in self.grid.add(gaze):
            self.rings.write(k, self._distances(self._state_for(t_ns, fallback), ids, xy))

    def _distances(
        self, state: GameState, ids: tuple[str, ...], xy: tuple[float, float] | None
    ) -> FloatArray:
        """Distance (mm) from the gaze point ``xy`` to each object's centre in ``state``; NaN in
        a gap, and for an object the state does not have."""
        if xy is None:
            return np.full(len(ids), np.nan)
        key = (state.seq, state.t_ns, ids)
        centres = self._centres.get(key)
        if centres is None:
            if len(self._centres) > 16:
                self._centres.clear()
            pos = {o.id: (o.x_mm, o.y_mm) for o in state.objects}
            centres = np.array([pos.get(i, (np.nan, np.nan)) for i in ids]).reshape(-1, 2)
            self._centres[key] = centres
        return np.hypot(centres[:, 0] - xy[0], centres[:, 1] - xy[1])

    def on_gaze(self, gaze: ScreenGaze, predict: bool = True) -> IntentPrediction | None:
        """Take in one gaze sample; return the prediction for it (unless ``predict`` is false: a
        backlogged role still feeds every sample into the history but predicts only the newest)."""
        state = self.state_at(gaze.t_ns)
        if state is None or not state.objects:
            self._early.append(gaze)
            return None
        t0, cpu0 = time.perf_counter_ns(), time.thread_time_ns()
        ids = tuple(o.id for o in state.objects)
        if (state.trial, ids) != self._rings_key:
            # a new trial (or layout) starts an empty history, as its recording starts one
            self._rings_key = (state.trial, ids)
            self.rings.reset(ids)
            self.grid.reset()
            for early in self._early:
                self._take(early, ids, state)
            self._early.clear()
        # every sample of the trial enters the history, also before the game runs (as the
        # recording has them); predictions are made only while it runs
        self._take(gaze, ids, state)
        if not predict or not state.running:
            return None
        action = "pick" if state.held is None else "place"
        context: Any = (
            self.rules.pick(state) if state.held is None else self.rules.place(state, state.held.block_type)
        )
        scorer = self.scorers[action]
        probabilities = scorer.probabilities(context, self.rings.windows())
        predicted = max(probabilities, key=probabilities.__getitem__) if probabilities else None
        return IntentPrediction(
            t_ns=gaze.t_ns,
            action=action,  # type: ignore[arg-type]
            candidates=[Candidate(id=k, probability=v) for k, v in probabilities.items()],
            predicted_id=predicted,
            compute_ns=time.perf_counter_ns() - t0,
            model=scorer.model,
            state_t_ns=state.t_ns,
            cpu_ns=time.thread_time_ns() - cpu0,
        )
