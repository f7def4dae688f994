"""Episodes and gaze distance series from MCAP recordings.

One recording is one trial. Its gaze (``.../fusion/gaze``) is resampled onto a uniform grid at
``rate_hz`` (see :mod:`predictor.series`), and for every object the game shows the distance between
the gaze point and the object's centre is kept for the *whole* trial, NaN where the tracker had no
gaze. Object positions come from the newest ``.../game/state`` at or before each grid point, so
moving objects are followed.

Episodes are cut at the game's events (``.../game/events``):

- a **pick** episode runs from the trial start, the previous place or the previous mismatch to the
  trigger pull that picks; its label is the picked stock piece;
- a **place** episode runs from the pick to the release that places; its label is the cell.
- A **mismatch** (the piece released on a wrong cell goes back to the stock) ends its episode
  without a place episode: the release was not an intended, valid placement and its "label" would
  contradict the context features. The next pick (the re-pick) is an ordinary pick episode, flagged
  ``after_mismatch``.

An episode's context (candidates, matching cells, complete cells) is taken from the newest game
state strictly before its action, and stays fixed when the t_prior sweep slides the window back,
even past the episode's start: the window then simply holds the gaze before the episode, as a
live predictor would see it; before the first gaze sample of the trial it holds gaps.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, TypeAlias

import numpy as np
from numpy.typing import NDArray

from predictor.candidates import PickContext, PlaceContext
from predictor.errors import DatasetError
from predictor.series import FloatArray, grid_ns, hold_rows, resample
from runtime.keys import FUSION_GAZE, GAME_EVENTS, GAME_STATE
from runtime.messages import GameEvent, GameState, ScreenGaze
from runtime.recording import SESSION_METADATA, RecordingError, SessionMetadata, TrialRecording, read_metadata

Action: TypeAlias = Literal["pick", "place"]
ACTIONS: tuple[Action, ...] = ("pick", "place")
GAZE_STREAM = FUSION_GAZE.suffix
STATE_STREAM = GAME_STATE.suffix
EVENTS_STREAM = GAME_EVENTS.suffix
DEFAULT_RATE_HZ = 75.0
#: The longest a trial's gaze may span: the gaze grid is at most this long (270,000 rows at 75 Hz),
#: whatever a file holds (one sample stamped 10^15 ns on asked for 559 GiB).
MAX_TRIAL_S = 3600
#: The most objects a trial's game states may show (a column of the distance matrix each).
MAX_OBJECTS = 256


@dataclass(frozen=True)
class TrialInfo:
    """Who and what a recording is, from its ``blockcopy.session`` metadata."""

    path: str
    participant: str
    session: str
    trial: int
    trial_name: str
    practice: bool
    source: str
    #: How gaze was recorded (GAIPAT: ``remote`` or ``head_mounted``; empty when not given).
    setup: str = ""
    #: The whole ``blockcopy.session`` metadata (task rules read e.g. GAIPAT's ``steps``).
    metadata: dict[str, str] = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_metadata(cls, path: Path, meta: dict[str, str]) -> TrialInfo:
        if "participant" not in meta:
            raise DatasetError(
                f"{path}: metadata {SESSION_METADATA!r} has no 'participant' (keys: {sorted(meta)})"
            )
        try:
            typed = SessionMetadata.from_mcap(meta, path)
        except RecordingError as err:
            raise DatasetError(str(err)) from err
        return cls(
            path=str(path),
            participant=typed.participant,
            session=typed.session,
            trial=typed.trial,
            trial_name=typed.trial_name,
            practice=typed.practice,
            source=typed.source,
            setup=typed.extra.get("setup", ""),
            metadata=dict(meta),
        )


@dataclass(frozen=True)
class TrialSeries:
    """One trial's gaze distance to every object on a uniform grid (``distances_mm``: time x object)."""

    info: TrialInfo
    t_ns: NDArray[np.int64]
    rate_hz: float
    object_ids: tuple[str, ...]
    distances_mm: FloatArray
    columns: dict[str, int] = field(repr=False, compare=False, default_factory=dict)

    def __post_init__(self) -> None:
        self.columns.update({oid: i for i, oid in enumerate(self.object_ids)})

    def index_at(self, t_ns: int) -> int:
        """The newest grid point at or before ``t_ns`` (the window ends there, just before the action)."""
        return int(np.searchsorted(self.t_ns, t_ns, side="right")) - 1

    def nearest_index(self, t_ns: int) -> int:
        """The grid point nearest ``t_ns``: a sample's own point. The grid is rounded to whole ns
        from the first sample, the samples from their own start, so a sample can fall 1 ns before
        its grid point, where :meth:`index_at` would name the point before."""
        half_ns = round(0.5e9 / self.rate_hz)
        return min(max(self.index_at(t_ns + half_ns), 0), len(self.t_ns) - 1)


@dataclass(frozen=True)
class Episode:
    """One pick or place: its window end, its candidates, its label and its fixed context."""

    action: Action
    trial: int
    start_index: int
    action_index: int
    duration_ns: int
    candidates: tuple[str, ...]
    label: int
    context: PickContext | PlaceContext
    low_chance: bool
    after_mismatch: bool = False

    @property
    def n_valid(self) -> int:
        """Candidates that are reasonable choices: a stock piece with an open matching cell, or an
        open cell matching the held piece (at least 1)."""
        if isinstance(self.context, PickContext):
            n = sum(1 for p in self.context.partners if p)
        else:
            n = sum(
                1 for m, c in zip(self.context.matches, self.context.complete, strict=True) if m and not c
            )
        return max(n, 1)

    @property
    def chance(self) -> float:
        """The paper's chance: a random pick among the valid candidates."""
        return 1.0 / self.n_valid

    @property
    def uniform_chance(self) -> float:
        """A random pick among all candidates."""
        return 1.0 / len(self.candidates)


@dataclass(frozen=True)
class Dataset:
    """The trials and episodes of a set of recordings."""

    trials: tuple[TrialSeries, ...]
    episodes: tuple[Episode, ...]
    rate_hz: float
    #: The VAP σ the recordings' task rules suggest (None when their rules disagree).
    vap_sigma_mm: float | None = None
    #: The gap filling the recordings' task rules suggest (None when their rules disagree).
    gap_fill: str | None = None

    def of(self, action: Action) -> list[Episode]:
        return [e for e in self.episodes if e.action == action]

    def participant(self, episode: Episode) -> str:
        return self.trials[episode.trial].info.participant

    def setup(self, episode: Episode) -> str:
        return self.trials[episode.trial].info.setup

    def summary(self) -> dict[str, object]:
        return {
            "trials": len(self.trials),
            "participants": sorted({t.info.participant for t in self.trials}),
            "rate_hz": self.rate_hz,
            **{f"{a}_episodes": len(self.of(a)) for a in ACTIONS},
            "gap_fraction": _gap_fraction(self.trials),
        }


def _gap_fraction(trials: Iterable[TrialSeries]) -> float:
    total = gaps = 0
    for t in trials:
        if t.distances_mm.size:
            total += t.distances_mm.shape[0]
            gaps += int(np.isnan(t.distances_mm[:, 0]).sum())
    return gaps / total if total else 0.0


@dataclass
class _Streams:
    gaze: list[ScreenGaze] = field(default_factory=list)
    states: list[GameState] = field(default_factory=list)
    events: list[GameEvent] = field(default_factory=list)
    #: The channel each stream was read from (by stream name), for errors that name a message.
    topics: dict[str, str] = field(default_factory=dict)


def _read_streams(path: Path) -> _Streams:
    trial = TrialRecording.open(path, (FUSION_GAZE, GAME_STATE, GAME_EVENTS))
    streams = _Streams(trial.of(FUSION_GAZE), trial.of(GAME_STATE), trial.of(GAME_EVENTS))
    streams.topics = {"gaze": trial.topics.get(FUSION_GAZE, ""), "states": trial.topics.get(GAME_STATE, "")}
    for name in ("gaze", "states", "events"):
        if not getattr(streams, name):
            raise DatasetError(
                f"{path}: no {name} messages (channels ending in {GAZE_STREAM}, "
                f"{STATE_STREAM}, {EVENTS_STREAM} are needed)"
            )
    _check_span(path, streams.topics["gaze"], streams.gaze)
    _check_objects(path, streams.topics["states"], streams.states)
    return streams


def _check_span(path: Path, topic: str, gaze: list[ScreenGaze]) -> None:
    """A :class:`DatasetError` naming the gaze sample farthest from the others when the trial's
    gaze (sorted by time) spans more than :data:`MAX_TRIAL_S`."""
    first, last = gaze[0], gaze[-1]
    if last.t_ns - first.t_ns <= MAX_TRIAL_S * 1_000_000_000:
        return
    median_ns = gaze[len(gaze) // 2].t_ns
    odd = last if last.t_ns - median_ns >= median_ns - first.t_ns else first
    raise DatasetError(
        f"{path}: {topic} message {odd.seq} (t_ns {odd.t_ns}) lies {abs(odd.t_ns - median_ns) / 1e9:.0f} s "
        f"from the trial's median gaze sample: a trial's gaze spans at most {MAX_TRIAL_S} s"
    )


def _check_objects(path: Path, topic: str, states: list[GameState]) -> None:
    """A :class:`DatasetError` naming the state that brings the trial over :data:`MAX_OBJECTS`."""
    seen: set[str] = set()
    for state in states:
        seen.update(o.id for o in state.objects)
        if len(seen) > MAX_OBJECTS:
            raise DatasetError(
                f"{path}: {topic} message {state.seq}: {len(seen)} objects in the trial so far, "
                f"more than the {MAX_OBJECTS} a trial may show"
            )


def _gaze_grid(gaze: list[ScreenGaze], rate_hz: float) -> tuple[NDArray[np.int64], FloatArray]:
    t = np.array([g.t_ns for g in gaze], dtype=np.int64)
    xy = np.array(
        [
            (g.x_mm, g.y_mm) if g.valid and g.x_mm is not None and g.y_mm is not None else (np.nan, np.nan)
            for g in gaze
        ],
        dtype=np.float64,
    )
    grid = grid_ns(int(t[0]), int(t[-1]), rate_hz)
    return grid, resample(t, xy, grid)


def _object_positions(states: list[GameState], grid: NDArray[np.int64]) -> tuple[tuple[str, ...], FloatArray]:
    ids = tuple(dict.fromkeys(o.id for s in states for o in s.objects))
    col = {oid: i for i, oid in enumerate(ids)}
    pos = np.full((len(states), len(ids), 2), np.nan)
    for i, s in enumerate(states):
        for o in s.objects:
            pos[i, col[o.id]] = (o.x_mm, o.y_mm)
    # An object missing from a state keeps its previous position.
    for j in range(len(ids)):
        pos[:, j] = hold_rows(pos[:, j])
    state_t = np.array([s.t_ns for s in states], dtype=np.int64)
    at = np.clip(np.searchsorted(state_t, grid, side="right") - 1, 0, len(states) - 1)
    return ids, pos[at]


def load_trial(path: Path, rate_hz: float = DEFAULT_RATE_HZ) -> tuple[TrialSeries, _Streams]:
    """One recording's distance series (and its decoded streams, for the episodes)."""
    try:
        meta = read_metadata(path).get(SESSION_METADATA)
        if meta is None:
            raise DatasetError(f"{path}: no {SESSION_METADATA!r} metadata record: not a blockcopy recording")
        streams = _read_streams(path)
    except RecordingError as err:
        raise DatasetError(str(err)) from err
    grid, gaze_xy = _gaze_grid(streams.gaze, rate_hz)
    ids, pos = _object_positions(streams.states, grid)
    dist = np.hypot(gaze_xy[:, None, 0] - pos[:, :, 0], gaze_xy[:, None, 1] - pos[:, :, 1])
    info = TrialInfo.from_metadata(path, meta)
    return TrialSeries(info, grid, rate_hz, ids, dist), streams
