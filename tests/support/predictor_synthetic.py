"""A synthetic block-copy study written as real MCAP recordings, until ``blockcopy simulate`` exists.

The participant model is deliberately simple but has what the predictor relies on and what makes it
hard: fixations (200-600 ms) that hop between the intended object, its partner (the matching cell
before a pick) and distractors; a final fixation on the target that starts some hundreds of ms
before the action, but not always; per-sample noise and a per-fixation offset; blinks and longer
tracking losses; occasional mismatched placements and re-picks; per-participant differences.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from runtime.keys import FUSION_GAZE, GAME_EVENTS, GAME_STATE, SessionKeys
from runtime.messages import GameEvent, GameObject, GameState, HeldPiece, ScreenGaze
from runtime.recording import RecordingWriter

NS = 1_000_000_000
GAZE_PERIOD_NS = NS // 75
STATE_PERIOD_NS = NS // 30
CELL_MM = 65.0
STOCK = [(82.5, 166.5), (247.5, 166.5), (82.5, 331.5), (247.5, 331.5)]
CELLS = [(415.3 + c * 77.0, 133.55 + r * 77.0) for r in range(4) for c in range(6)]


@dataclass
class Participant:
    """How one simulated participant looks: noise, how reliably the last fixation is on the target."""

    name: str
    noise_mm: float
    final_on_target: float
    lead_s: float
    blink_rate_hz: float


@dataclass
class _Trial:
    rng: np.random.Generator
    cell_types: list[int]
    complete: list[bool]
    stock_left: list[int]
    t_ns: int = NS
    gaze: list[tuple[int, float, float, bool]] = field(default_factory=list)
    events: list[GameEvent] = field(default_factory=list)
    held: list[tuple[int, int | None]] = field(default_factory=list)  # (t_ns, held type) changes
    completions: list[tuple[int, int]] = field(default_factory=list)  # (t_ns, cell)
    stock_changes: list[tuple[int, int, int]] = field(default_factory=list)  # (t_ns, type, left)


def make_participant(rng: np.random.Generator, i: int) -> Participant:
    return Participant(
        name=f"P{i:02d}",
        noise_mm=float(rng.uniform(6, 18)),
        final_on_target=float(rng.uniform(0.75, 0.97)),
        lead_s=float(rng.uniform(0.3, 0.8)),
        blink_rate_hz=float(rng.uniform(0.15, 0.4)),
    )


def _fixate(tr: _Trial, p: Participant, target: tuple[float, float], dur_s: float) -> None:
    off = tr.rng.normal(0, 12, 2)
    n = max(1, int(dur_s * 75))
    for _ in range(n):
        tr.t_ns += GAZE_PERIOD_NS + int(tr.rng.integers(-300_000, 300_000))
        xy = np.asarray(target) + off + tr.rng.normal(0, p.noise_mm, 2)
        tr.gaze.append((tr.t_ns, float(xy[0]), float(xy[1]), True))


def _look(
    tr: _Trial,
    p: Participant,
    targets: list[tuple[float, float]],
    weights: list[float],
    final: tuple[float, float],
    duration_s: float,
) -> None:
    """Fixations on weighted targets for ``duration_s``, the last ``lead_s`` mostly on ``final``."""
    end_ns = tr.t_ns + int(duration_s * NS)
    lead_ns = int(max(0.15, tr.rng.normal(p.lead_s, 0.15)) * NS)
    w = np.asarray(weights) / np.sum(weights)
    while tr.t_ns < end_ns - lead_ns:
        k = int(tr.rng.choice(len(targets), p=w))
        _fixate(tr, p, targets[k], min(float(tr.rng.uniform(0.2, 0.6)), (end_ns - lead_ns - tr.t_ns) / NS))
    last = final if tr.rng.random() < p.final_on_target else targets[int(tr.rng.choice(len(targets), p=w))]
    _fixate(tr, p, last, max((end_ns - tr.t_ns) / NS, 0.02))


def _open_cells(tr: _Trial, block_type: int | None = None) -> list[int]:
    return [
        i
        for i, c in enumerate(tr.complete)
        if not c and (block_type is None or tr.cell_types[i] == block_type)
    ]


def _episode(tr: _Trial, p: Participant, trial: int, mismatch_rate: float) -> None:
    target_cell = int(tr.rng.choice(_open_cells(tr)))
    typ = tr.cell_types[target_cell]
    stock_xy = [STOCK[t] for t in range(4) if tr.stock_left[t] > 0]
    # Pick: mostly the target piece and its cell, some other stock and cells.
    others = [CELLS[int(i)] for i in tr.rng.choice(24, 3, replace=False)]
    targets = [STOCK[typ], CELLS[target_cell], *stock_xy, *others]
    weights = [3.0, 2.0, *[1.0] * len(stock_xy), *[0.5] * len(others)]
    _look(tr, p, targets, weights, STOCK[typ], float(np.clip(tr.rng.normal(3.6, 1.3), 1.2, 8)))
    while True:
        tr.events.append(
            GameEvent(
                t_ns=tr.t_ns,
                trial=trial,
                kind="pick",
                object_id=f"stock/{typ}",
                block_type=typ,
                orientation=0,
            )
        )
        tr.held.append((tr.t_ns, typ))
        competitors = [CELLS[i] for i in _open_cells(tr, typ)]
        targets = [CELLS[target_cell], *competitors, *[CELLS[int(i)] for i in tr.rng.choice(24, 2)]]
        weights = [3.0, *[1.5] * len(competitors), 0.5, 0.5]
        if tr.rng.random() < mismatch_rate:
            wrong = int(tr.rng.choice([i for i in range(24) if tr.cell_types[i] != typ]))
            _look(tr, p, targets, weights, CELLS[wrong], float(np.clip(tr.rng.normal(3.0, 1), 1.0, 8)))
            tr.events.append(GameEvent(t_ns=tr.t_ns, trial=trial, kind="mismatch", object_id=f"cell/{wrong}"))
            tr.held.append((tr.t_ns, None))
            _look(tr, p, [STOCK[typ], CELLS[target_cell]], [3, 1], STOCK[typ], 1.5)
            continue
        _look(tr, p, targets, weights, CELLS[target_cell], float(np.clip(tr.rng.normal(4.6, 1.3), 1.5, 9)))
        break
    tr.events.append(
        GameEvent(
            t_ns=tr.t_ns,
            trial=trial,
            kind="place",
            object_id=f"cell/{target_cell}",
            block_type=typ,
            orientation=0,
        )
    )
    tr.held.append((tr.t_ns, None))
    tr.complete[target_cell] = True
    tr.completions.append((tr.t_ns, target_cell))
    tr.stock_left[typ] -= 1
    tr.stock_changes.append((tr.t_ns, typ, tr.stock_left[typ]))


def _blink(gaze: list[tuple[int, float, float, bool]], rng: np.random.Generator, p: Participant) -> None:
    duration_s = len(gaze) / 75
    for _ in range(rng.poisson(p.blink_rate_hz * duration_s)):
        start = int(rng.integers(0, len(gaze)))
        length = int(rng.uniform(0.1, 0.3) * 75) if rng.random() < 0.85 else int(rng.uniform(0.5, 1.5) * 75)
        for i in range(start, min(start + length, len(gaze))):
            t, _, _, _ = gaze[i]
            gaze[i] = (t, float("nan"), float("nan"), False)


def _state_at(tr: _Trial, t_ns: int, trial: int, initial_complete: list[bool]) -> GameState:
    complete = list(initial_complete)
    for t, cell in tr.completions:
        if t <= t_ns:
            complete[cell] = True
    left = [sum(1 for i in range(24) if tr.cell_types[i] == k and not initial_complete[i]) for k in range(4)]
    for t, typ, n in tr.stock_changes:
        if t <= t_ns:
            left[typ] = n
    held = None
    for t, h in tr.held:
        if t <= t_ns:
            held = h
    objects = [
        GameObject(
            id=f"stock/{k}",
            kind="stock",
            block_type=k,
            orientation=0,
            x_mm=x,
            y_mm=y,
            size_mm=CELL_MM,
            present=left[k] > 0 and held != k,
        )
        for k, (x, y) in enumerate(STOCK)
    ]
    objects += [
        GameObject(
            id=f"cell/{i}",
            kind="cell",
            block_type=tr.cell_types[i],
            orientation=0,
            x_mm=x,
            y_mm=y,
            size_mm=CELL_MM,
            complete=complete[i],
        )
        for i, (x, y) in enumerate(CELLS)
    ]
    return GameState(
        t_ns=t_ns,
        trial=trial,
        running=True,
        objects=objects,
        held=None if held is None else HeldPiece(block_type=held, orientation=0, from_id=f"stock/{held}"),
        gripper="open",
        gripper_progress=0.0,
        tip_x_mm=None,
        tip_y_mm=None,
        placed=sum(complete) - sum(initial_complete),
        to_place=24 - sum(initial_complete),
    )


def write_trial(
    path: Path,
    p: Participant,
    trial: int,
    seed: int,
    n_places: int = 19,
    practice: bool = False,
    mismatch_rate: float = 0.03,
) -> None:
    """One trial as an MCAP recording."""
    rng = np.random.default_rng(seed)
    cell_types = [int(t) for t in rng.permutation(np.repeat(np.arange(4), 6))]
    complete = [False] * 24
    for i in rng.choice(24, 5, replace=False):
        complete[int(i)] = True
    tr = _Trial(
        rng,
        cell_types,
        list(complete),
        [sum(1 for i in range(24) if cell_types[i] == k and not complete[i]) for k in range(4)],
    )
    tr.events.append(GameEvent(t_ns=tr.t_ns, trial=trial, kind="trial_start"))
    for _ in range(min(n_places, 19)):
        _episode(tr, p, trial, mismatch_rate)
    tr.events.append(GameEvent(t_ns=tr.t_ns, trial=trial, kind="trial_complete"))
    _blink(tr.gaze, rng, p)
    keys = SessionKeys(f"s{p.name}")
    meta = {
        "participant": p.name,
        "session": keys.session,
        "trial": str(trial),
        "trial_name": f"t{trial}",
        "practice": "true" if practice else "false",
        "source": "batch",
    }
    msgs: list[tuple[int, str, object]] = []
    for seq, (t, x, y, ok) in enumerate(tr.gaze):
        msgs.append(
            (
                t,
                keys.data(*FUSION_GAZE),
                ScreenGaze(
                    t_ns=t, seq=seq, x_mm=x if ok else None, y_mm=y if ok else None, valid=ok, on_screen=ok
                ),
            )
        )
    for seq, t in enumerate(range(NS - STATE_PERIOD_NS, tr.t_ns + STATE_PERIOD_NS, STATE_PERIOD_NS)):
        msgs.append((t, keys.data(*GAME_STATE), _replace_seq(_state_at(tr, t, trial, complete), seq)))
    for seq, ev in enumerate(tr.events):
        msgs.append((ev.t_ns, keys.data(*GAME_EVENTS), _replace_seq(ev, seq)))
    msgs.sort(key=lambda m: m[0])
    with RecordingWriter(path, meta) as w:
        for t, key, msg in msgs:
            w.write(key, msg, t)  # type: ignore[arg-type]


def _replace_seq(msg, seq):  # type: ignore[no-untyped-def]
    import msgspec

    return msgspec.structs.replace(msg, seq=seq)


def write_study(
    root: Path, participants: int, trials: int, seed: int = 0, n_places: int = 19, practice: bool = True
) -> list[Path]:
    """``participants`` x ``trials`` recordings (plus one practice trial each) under ``root``."""
    rng = np.random.default_rng(seed)
    paths: list[Path] = []
    for i in range(participants):
        p = make_participant(rng, i)
        for k in range(trials + int(practice)):
            path = root / p.name / f"trial{k}.mcap"
            write_trial(
                path, p, k, seed=int(rng.integers(1 << 31)), n_places=n_places, practice=practice and k == 0
            )
            paths.append(path)
    return paths
