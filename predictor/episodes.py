"""Cutting a trial's events into pick and place episodes (the rules are in :mod:`predictor.dataset`;
the candidate sets in :mod:`predictor.candidates` and :mod:`predictor.gaipat_rules`)."""

from __future__ import annotations

import bisect
import logging
import multiprocessing
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

from predictor.candidates import BlockCopyRules, PickContext, PlaceContext, Rules
from predictor.dataset import DEFAULT_RATE_HZ, Action, Dataset, Episode, TrialSeries, _Streams, load_trial
from predictor.errors import DatasetError
from predictor.gaipat_rules import GaipatRules
from predictor.progress import stage
from predictor.workers import worker_count
from runtime.messages import GameEvent, GameState
from runtime.recording import find_recordings

log = logging.getLogger(__name__)


@dataclass
class _Cursor:
    """Where the current episode started, and what the last pick was."""

    start_ns: int
    pick: GameEvent | None = None
    after_mismatch: bool = False


class _StateLookup:
    def __init__(self, states: list[GameState]) -> None:
        self._states = states
        self._t = [s.t_ns for s in states]

    def before(self, t_ns: int) -> GameState:
        """The newest state strictly before ``t_ns`` (the first state if there is none)."""
        return self._states[max(bisect.bisect_left(self._t, t_ns) - 1, 0)]


def trial_episodes(trial: TrialSeries, streams: _Streams, index: int, rules: Rules) -> list[Episode]:
    """Every pick and place episode of one trial, in time order."""
    states = _StateLookup(streams.states)
    cursor = _Cursor(start_ns=int(trial.t_ns[0]))
    episodes: list[Episode] = []
    for ev in streams.events:
        if ev.kind == "trial_start":
            cursor = _Cursor(start_ns=ev.t_ns)
        elif ev.kind == "pick":
            ep = _pick(trial, index, cursor, ev, states.before(ev.t_ns), rules)
            if ep is not None:
                episodes.append(ep)
            cursor = _Cursor(start_ns=ev.t_ns, pick=ev)
        elif ev.kind == "place":
            ep = _place(trial, index, cursor, ev, states.before(ev.t_ns), rules)
            if ep is not None:
                episodes.append(ep)
            cursor = _Cursor(start_ns=ev.t_ns)
        elif ev.kind == "mismatch":
            cursor = _Cursor(start_ns=ev.t_ns, after_mismatch=True)
    return episodes


def _window(trial: TrialSeries, start_ns: int, action_ns: int) -> tuple[int, int]:
    return max(trial.index_at(start_ns), 0), trial.index_at(action_ns)


def _pick(
    trial: TrialSeries, index: int, cursor: _Cursor, ev: GameEvent, state: GameState, rules: Rules
) -> Episode | None:
    ctx = rules.pick(state)
    return _episode("pick", trial, index, cursor, ev, ctx, rules.pick_is_low_chance(ctx))


def _place(
    trial: TrialSeries, index: int, cursor: _Cursor, ev: GameEvent, state: GameState, rules: Rules
) -> Episode | None:
    held_type = state.held.block_type if state.held is not None else None
    if held_type is None and cursor.pick is not None:
        held_type = cursor.pick.block_type
    if held_type is None or cursor.pick is None:
        log.warning("%s: place at %d ns without a held piece; episode skipped", trial.info.path, ev.t_ns)
        return None
    ctx = rules.place(state, held_type)
    if ev.object_id not in ctx.candidates and not any(
        o.id == ev.object_id and o.kind == "cell" for o in state.objects
    ):
        raise DatasetError(f"{trial.info.path}: place on {ev.object_id!r} at {ev.t_ns} ns, not a cell")
    # A task may leave cells out (GAIPAT: complete ones, those above an open one): skipped below.
    return _episode("place", trial, index, cursor, ev, ctx, rules.place_is_low_chance(ctx))


def _episode(
    action: Action,
    trial: TrialSeries,
    index: int,
    cursor: _Cursor,
    ev: GameEvent,
    ctx: PickContext | PlaceContext,
    low_chance: bool,
) -> Episode | None:
    """The episode from ``cursor`` to the action ``ev``; None when the action comes before the
    trial's first gaze sample, or (warned) when the action had no candidates at all. An action on an
    object that is not a candidate is an episode all the same, with ``label`` -1: every model misses
    it (dropping it would flatter every accuracy)."""
    if not ctx.candidates:
        path = trial.info.path
        log.warning("%s: %s at %d ns without any candidate; episode skipped", path, action, ev.t_ns)
        return None
    if ev.object_id not in ctx.candidates:
        log.info(
            "%s: %s of %r at %d ns is not a %s candidate %s; kept as a miss",
            trial.info.path,
            action,
            ev.object_id,
            ev.t_ns,
            action,
            ctx.candidates,
        )
    start, end = _window(trial, cursor.start_ns, ev.t_ns)
    if end < 0:
        return None
    return Episode(
        action=action,
        trial=index,
        start_index=start,
        action_index=end,
        duration_ns=ev.t_ns - cursor.start_ns,
        candidates=ctx.candidates,
        label=ctx.candidates.index(ev.object_id) if ev.object_id in ctx.candidates else -1,
        context=ctx,
        low_chance=low_chance,
        after_mismatch=cursor.after_mismatch,
    )


def rules_for(meta: dict[str, str]) -> Rules:
    """The task rules of a recording, from its metadata: ``source: gaipat`` -> :class:`GaipatRules`
    (with its figure's ``steps``), anything else -> :class:`BlockCopyRules`."""
    if meta.get("source") == "gaipat":
        return GaipatRules.from_metadata(meta)
    return BlockCopyRules()


Loaded = tuple[TrialSeries, list[Episode], tuple[float, str]] | None

#: Below this many recordings, loading stays in this process (a pool costs about a second).
PARALLEL_FROM = 8


def _load_one(path: Path, rate_hz: float, rules: Rules | None, include_practice: bool) -> Loaded:
    """One recording's trial and episodes (their ``trial`` index is set by the caller); None for a
    practice trial left out."""
    trial, streams = load_trial(path, rate_hz)
    if trial.info.practice and not include_practice:
        return None
    trial_rules = rules or rules_for(trial.info.metadata)
    episodes = trial_episodes(trial, streams, 0, trial_rules)
    return trial, episodes, (trial_rules.vap_sigma_mm, trial_rules.gap_fill)


def _load_all(
    files: list[Path], rate_hz: float, rules: Rules | None, include_practice: bool, n_jobs: int
) -> list[Loaded]:
    """Decoding recordings is the slow part of loading: worker processes share it."""
    workers = min(worker_count(n_jobs), len(files))
    bar = stage(f"loading {len(files)} recordings", len(files))
    out: list[Loaded] = []
    if len(files) < PARALLEL_FROM or workers == 1:
        for f in files:
            out.append(_load_one(f, rate_hz, rules, include_practice))
            bar.advance()
        return out
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        n = len(files)
        for loaded in pool.map(_load_one, files, [rate_hz] * n, [rules] * n, [include_practice] * n):
            out.append(loaded)
            bar.advance()
    return out


def load_dataset(
    paths: Iterable[Path | str],
    rate_hz: float = DEFAULT_RATE_HZ,
    rules: Rules | None = None,
    include_practice: bool = False,
    n_jobs: int = -1,
) -> Dataset:
    """Every non-practice trial found under ``paths`` (files or directories), and its episodes.

    ``rules``: the candidate rules for every recording; None chooses them per recording
    (:func:`rules_for`). ``n_jobs``: worker processes for decoding (joblib's convention, -1: one
    per core)."""
    trials: list[TrialSeries] = []
    episodes: list[Episode] = []
    hints: set[tuple[float, str]] = set()
    files = find_recordings(paths)
    for loaded in _load_all(files, rate_hz, rules, include_practice, n_jobs):
        if loaded is None:
            continue
        trial, trial_episodes_, hint = loaded
        hints.add(hint)
        episodes.extend(replace(e, trial=len(trials)) for e in trial_episodes_)
        trials.append(trial)
    if not episodes:
        raise DatasetError(f"no episodes in {len(files)} recording(s) under {[str(p) for p in paths]}")
    sigma, fill = hints.pop() if len(hints) == 1 else (None, None)
    return Dataset(tuple(trials), tuple(episodes), rate_hz, sigma, fill)


__all__ = ["DEFAULT_RATE_HZ", "load_dataset", "rules_for", "trial_episodes"]
