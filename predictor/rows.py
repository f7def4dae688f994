"""Candidate rows (see :mod:`predictor.features`) for every episode and every window shift.

For each row the distance channels are cut once, ``W + max_shift`` samples ending at the action, so
the row at shift ``s`` (the window ending ``s`` samples before the action) is a plain slice.
Samples before the trial's first gaze sample are gaps (NaN).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from predictor.candidates import NO_ORDER, PickContext, PlaceContext
from predictor.dataset import Action, Dataset, Episode, TrialSeries
from predictor.series import FloatArray


@dataclass(frozen=True)
class RowSet:
    """The rows of one action's episodes: ``segments`` (rows, channels, W + max_shift) distances,
    ``extra`` (rows, E) context columns, ``y`` chosen (0/1), ``episode`` the row's episode index."""

    action: Action
    episodes: tuple[Episode, ...]
    segments: NDArray[np.float32]
    extra: FloatArray
    y: NDArray[np.int64]
    episode: NDArray[np.int64]
    window: int
    max_shift: int

    def X(self, shift: int = 0, rows: NDArray[np.int64] | None = None) -> FloatArray:
        """The feature rows with the window ending ``shift`` samples before the action."""
        if not 0 <= shift <= self.max_shift:
            raise ValueError(f"shift {shift}, expected 0..{self.max_shift}")
        seg = self.segments if rows is None else self.segments[rows]
        extra = self.extra if rows is None else self.extra[rows]
        end = seg.shape[2] - shift
        win = seg[:, :, end - self.window : end].reshape(len(seg), -1)
        return np.hstack([win, extra.astype(np.float32)])

    @property
    def valid(self) -> NDArray[np.bool_]:
        """Rows of candidates that can be chosen: a stock piece with an open matching cell (pick), an
        open cell of the held piece's type (place); read from the context columns."""
        if self.action == "pick":
            return self.extra[:, 0] > 0
        return (self.extra[:, 0] > 0) & (self.extra[:, 1] == 0)

    def scored(self, n_shifts: int) -> NDArray[np.bool_]:
        """(shifts, episodes): which windows are scored. A place window that ends before its pick
        is not: its context (the held piece's type) is not known yet, so a live predictor could not
        score it. Every pick window is (its context holds from the trial start)."""
        shifts = np.arange(n_shifts)[:, None]
        if self.action == "pick":
            return np.ones((n_shifts, len(self.episodes)), dtype=bool)
        since_pick = np.array([e.action_index - e.start_index for e in self.episodes], dtype=np.int64)
        return shifts <= since_pick[None, :]

    @property
    def has_target(self) -> NDArray[np.bool_]:
        """Per row, whether its episode's chosen object is among the candidates. An episode whose
        target is not is scored (a miss for every model) but never trained on: it has no positive
        row, and its rows would teach that none of them was chosen."""
        return np.array([e.label >= 0 for e in self.episodes], dtype=bool)[self.episode]

    def trainable(self, rows: NDArray[np.int64]) -> NDArray[np.int64]:
        """``rows`` without those of episodes whose target is not a candidate."""
        return rows[self.has_target[rows]]

    def at_shifts(
        self, rows: NDArray[np.int64], shifts: Sequence[int]
    ) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64]]:
        """``rows`` with the window at each of ``shifts``, stacked: (X, y, episode), each (episode,
        shift) an episode of its own (``episode + k * len(episodes)`` for the k-th shift), so its
        candidates compete only with each other. A window not scored at its shift (:meth:`scored`:
        a place window that ends before its pick) is left out, as the sweep leaves it out."""
        n_eps = len(self.episodes)
        scored = self.scored(max(shifts, default=0) + 1)
        Xs, ys, gs = [], [], []
        for k, shift in enumerate(shifts):
            keep = rows[scored[shift, self.episode[rows]]]
            Xs.append(self.X(shift, keep))
            ys.append(self.y[keep])
            gs.append(self.episode[keep] + k * n_eps)
        return np.vstack(Xs), np.concatenate(ys), np.concatenate(gs)

    def rows_of(self, episodes: NDArray[np.int64]) -> NDArray[np.int64]:
        """Row indices of the given episodes (sorted, so episodes stay contiguous)."""
        return np.flatnonzero(np.isin(self.episode, episodes))


def max_partners(context: PickContext | PlaceContext) -> int:
    return max((len(p) for p in context.partners), default=0) if isinstance(context, PickContext) else 0


def row_layout(
    context: PickContext | PlaceContext, i: int, n_partners: int
) -> tuple[list[str | None], list[float]]:
    """Candidate ``i``'s row: the objects whose distance windows it holds (``None``: padding), and its
    context columns (:mod:`predictor.features`: a pick's ``n_partners, step_rank, type_rank``, a
    place's ``matches, complete, step_rank, type_rank``; a rank is :data:`NO_ORDER` for a task
    without an order of steps). The one definition of a row, used offline and online."""
    order = [float(r[i]) if r else float(NO_ORDER) for r in (context.step_rank, context.type_rank)]
    if isinstance(context, PickContext):
        partners: list[str | None] = list(context.partners[i])
        ids = [context.candidates[i], *partners, *[None] * (n_partners - len(partners))]
        return ids, [float(len(partners)), *order]
    return [context.candidates[i]], [float(context.matches[i]), float(context.complete[i]), *order]


def _cut(trial: TrialSeries, columns: list[int | None], end: int, length: int) -> NDArray[np.float32]:
    out = np.full((len(columns), length), np.nan, dtype=np.float32)
    start = end + 1 - length
    lo = max(start, 0)
    for i, c in enumerate(columns):
        if c is not None:
            out[i, lo - start :] = trial.distances_mm[lo : end + 1, c]
    return out


def build_rows(dataset: Dataset, action: Action, window: int, max_shift: int) -> RowSet:
    """Every candidate row of every ``action`` episode of ``dataset``."""
    episodes = tuple(dataset.of(action))
    length = window + max_shift
    n_partners = max((max_partners(e.context) for e in episodes), default=0)
    segs: list[NDArray[np.float32]] = []
    extra: list[list[float]] = []
    y: list[int] = []
    ep_index: list[int] = []
    for k, e in enumerate(episodes):
        trial = dataset.trials[e.trial]
        for i in range(len(e.candidates)):
            ids, ctx = row_layout(e.context, i, n_partners)
            segs.append(
                _cut(
                    trial, [None if o is None else trial.columns.get(o) for o in ids], e.action_index, length
                )
            )
            extra.append(ctx)
            y.append(int(i == e.label))
            ep_index.append(k)
    return RowSet(
        action,
        episodes,
        np.stack(segs),
        np.asarray(extra, dtype=np.float64),
        np.asarray(y, dtype=np.int64),
        np.asarray(ep_index, dtype=np.int64),
        window,
        max_shift,
    )
