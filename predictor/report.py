"""``blockcopy report RECORDING --out DIR``: how the live predictor did in one recorded trial.

From the online predictions a recording holds (``intent/pick``, ``intent/place``) and the game's
events and states, it writes to ``DIR``:

- ``episodes/<NN>-<pick|place>.png``: each episode's prediction profile (every candidate's
  probability over the time before the action, the chosen object thick);
- ``accuracy.png``: the online accuracy against t_prior, pick and place, with chance and the
  paper's points;
- ``report.md`` (one page, links the plots) and ``report.json`` (the same figures).

Episodes are cut by the offline dataset's rules (:mod:`predictor.episodes`, contexts from
:class:`~predictor.candidates.BlockCopyRules` on the newest state strictly before the action): a
pick runs from the trial start, the previous place or the previous mismatch to the trigger pull
that picks; a place from the pick to the release that places; a mismatch ends its episode without
a place episode. The online prediction at t_prior is the newest prediction of the episode's action
with ``t_ns`` ≤ action − t_prior and ≥ the episode's start; an episode with none there counts as
wrong (earlier predictions belong to another episode). Times are session time, as recorded.
"""

from __future__ import annotations

import bisect
import json
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from predictor.candidates import BlockCopyRules, PickContext, PlaceContext
from predictor.dataset import ACTIONS, Action
from predictor.errors import PredictorError
from predictor.plots import paper_points
from predictor.report_figures import plot_accuracy, plot_profile
from runtime import keys
from runtime.messages import GameEvent, GameState, IntentPrediction
from runtime.recording import SESSION_METADATA, RecordedMessage, RecordingError, TrialRecording, read_metadata

log = logging.getLogger(__name__)

NS = 1_000_000_000
T_PRIOR_MAX_S = 4.0
T_PRIOR_STEP_S = 1 / 75  # one gaze sample, as the paper's sweep
REPORTED_T_PRIOR_S = (0.0, 0.5, 1.0, 1.5, 3.0)
EXIT_ERROR = 2


class ReportError(PredictorError):
    """A recording a report cannot be made from (no predictions, no game states)."""


INTENT_STREAMS: dict[Action, str] = {"pick": keys.INTENT_PICK.suffix, "place": keys.INTENT_PLACE.suffix}


@dataclass
class TrialRecord:
    """What a report reads from one recording, sorted by ``t_ns``."""

    metadata: dict[str, str]
    states: list[GameState] = field(default_factory=list)
    events: list[GameEvent] = field(default_factory=list)
    predictions: dict[Action, list[RecordedMessage]] = field(default_factory=lambda: {a: [] for a in ACTIONS})

    @property
    def time_scale(self) -> float:
        return float(self.metadata.get("time_scale", "1.0"))

    def intents(self, action: Action) -> list[IntentPrediction]:
        return [r.message for r in self.predictions[action] if isinstance(r.message, IntentPrediction)]


def read_trial(path: Path) -> TrialRecord:
    """The states, events and online predictions of ``path``; :class:`ReportError` without any
    prediction channel (the session ran without the predictor role)."""
    try:
        recording = TrialRecording.open(
            path, (keys.GAME_STATE, keys.GAME_EVENTS, keys.INTENT_PICK, keys.INTENT_PLACE), keep_records=True
        )
        trial = TrialRecord(
            read_metadata(path).get(SESSION_METADATA, {}),
            recording.of(keys.GAME_STATE),
            recording.of(keys.GAME_EVENTS),
            {"pick": recording.records(keys.INTENT_PICK), "place": recording.records(keys.INTENT_PLACE)},
        )
    except RecordingError as err:
        raise ReportError(str(err)) from err
    except OSError as err:  # missing, a directory, unreadable
        raise ReportError(f"{path}: cannot read ({err.strerror})") from err
    if not any(trial.predictions.values()):
        raise ReportError(
            f"{path}: no online predictions (no channel ending in {' or '.join(INTENT_STREAMS.values())}):"
            " the session ran without the predictor role"
        )
    if not trial.states:
        raise ReportError(f"{path}: no game states (channel ending in {keys.GAME_STATE.suffix})")
    return trial


@dataclass(frozen=True)
class OnlineEpisode:
    """One pick or place and the online predictions made for it (``start_ns`` ≤ t_ns ≤ action)."""

    number: int
    action: Action
    start_ns: int
    action_ns: int
    chosen_id: str
    context: PickContext | PlaceContext
    predictions: tuple[IntentPrediction, ...]
    after_mismatch: bool = False

    @property
    def name(self) -> str:
        return f"{self.number:02d}-{self.action}"

    @property
    def n_valid(self) -> int:
        """Reasonable choices (as :attr:`predictor.dataset.Episode.n_valid`), at least 1."""
        if isinstance(self.context, PickContext):
            return max(sum(1 for p in self.context.partners if p), 1)
        pairs = zip(self.context.matches, self.context.complete, strict=True)
        return max(sum(1 for m, c in pairs if m and not c), 1)

    def predicted_at(self, t_ns: int) -> str | None:
        """The object the newest prediction at or before ``t_ns`` names (None: no prediction yet)."""
        i = bisect.bisect_right(self.predictions, t_ns, key=lambda p: p.t_ns)
        return self.predictions[i - 1].predicted_id if i else None

    def correct_at(self, t_prior_s: float) -> bool:
        return self.predicted_at(self.action_ns - round(t_prior_s * NS)) == self.chosen_id


def _in_window(
    predictions: list[IntentPrediction], start_ns: int, end_ns: int
) -> tuple[IntentPrediction, ...]:
    lo = bisect.bisect_left(predictions, start_ns, key=lambda p: p.t_ns)
    hi = bisect.bisect_right(predictions, end_ns, key=lambda p: p.t_ns)
    return tuple(predictions[lo:hi])


def cut_episodes(trial: TrialRecord, rules: BlockCopyRules | None = None) -> tuple[list[OnlineEpisode], int]:
    """The trial's episodes in time order, and how many actions were skipped (not a candidate)."""
    rules = rules or BlockCopyRules()
    state_t = [s.t_ns for s in trial.states]
    intents = {a: trial.intents(a) for a in ACTIONS}
    start_ns, pick, after_mismatch = trial.states[0].t_ns, None, False
    episodes: list[OnlineEpisode] = []
    skipped = 0
    for ev in trial.events:
        if ev.kind in ("trial_start", "mismatch"):
            start_ns, pick, after_mismatch = ev.t_ns, None, ev.kind == "mismatch"
            continue
        if ev.kind not in ACTIONS:
            continue
        state = trial.states[max(bisect.bisect_left(state_t, ev.t_ns) - 1, 0)]
        context = _context(rules, ev, state, pick)
        if context is None or ev.object_id not in context.candidates:
            log.warning(
                "%s of %r at %d ns is not a valid candidate; episode skipped", ev.kind, ev.object_id, ev.t_ns
            )
            skipped += 1
        else:
            action: Action = "pick" if ev.kind == "pick" else "place"
            episodes.append(
                OnlineEpisode(
                    number=len(episodes) + 1,
                    action=action,
                    start_ns=start_ns,
                    action_ns=ev.t_ns,
                    chosen_id=str(ev.object_id),
                    context=context,
                    predictions=_in_window(intents[action], start_ns, ev.t_ns),
                    after_mismatch=after_mismatch and action == "pick",
                )
            )
        start_ns, pick, after_mismatch = ev.t_ns, (ev if ev.kind == "pick" else None), False
    return episodes, skipped


def _context(
    rules: BlockCopyRules, ev: GameEvent, state: GameState, pick: GameEvent | None
) -> PickContext | PlaceContext | None:
    if ev.kind == "pick":
        return rules.pick(state)
    held_type = state.held.block_type if state.held is not None else None
    if held_type is None and pick is not None:
        held_type = pick.block_type
    return None if held_type is None or pick is None else rules.place(state, held_type)


def t_prior_grid() -> np.ndarray:
    return np.arange(round(T_PRIOR_MAX_S / T_PRIOR_STEP_S) + 1) * T_PRIOR_STEP_S


def accuracy(episodes: list[OnlineEpisode], t_prior_s: float) -> float | None:
    """Fraction of ``episodes`` whose online prediction ``t_prior_s`` before the action is right."""
    return sum(e.correct_at(t_prior_s) for e in episodes) / len(episodes) if episodes else None


def _mean_chance(episodes: list[OnlineEpisode]) -> float | None:
    """The paper's chance, 1 / valid candidates, averaged over ``episodes``."""
    return float(np.mean([1 / e.n_valid for e in episodes])) if episodes else None


def _percentiles_ms(values_ns: list[float]) -> dict[str, float | None]:
    if not values_ns:
        return {"p50": None, "p99": None, "max": None}
    ms = np.asarray(values_ns, dtype=float) / 1e6
    p50, p99 = np.percentile(ms, [50, 99])
    return {"p50": round(float(p50), 3), "p99": round(float(p99), 3), "max": round(float(ms.max()), 3)}


def profile(episode: OnlineEpisode) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Times (s, ≤ 0 at the action), candidate ids, probabilities (prediction x candidate, NaN if absent)."""
    ids = list(dict.fromkeys(c.id for p in episode.predictions for c in p.candidates))
    col = {oid: j for j, oid in enumerate(ids)}
    probabilities = np.full((len(episode.predictions), len(ids)), np.nan)
    for i, p in enumerate(episode.predictions):
        for c in p.candidates:
            probabilities[i, col[c.id]] = c.probability
    t_s = np.array([(p.t_ns - episode.action_ns) / NS for p in episode.predictions], dtype=float)
    return t_s, ids, probabilities


def _episode_entry(e: OnlineEpisode) -> dict[str, Any]:
    return {
        "number": e.number,
        "action": e.action,
        "chosen_id": e.chosen_id,
        "start_ns": e.start_ns,
        "action_ns": e.action_ns,
        "duration_s": round((e.action_ns - e.start_ns) / NS, 3),
        "candidates": len(e.context.candidates),
        "valid_candidates": e.n_valid,
        "after_mismatch": e.after_mismatch,
        "predictions": len(e.predictions),
        "predicted_at_0s": e.predicted_at(e.action_ns),
        "correct_at_0s": e.correct_at(0.0),
        "plot": f"episodes/{e.name}.png",
    }


def build_report(
    recording: Path, trial: TrialRecord, episodes: list[OnlineEpisode], skipped: int
) -> dict[str, Any]:
    """Every figure of the report, JSON-ready (None where there is nothing to measure)."""
    by_action = {a: [e for e in episodes if e.action == a] for a in ACTIONS}
    records = [r for a in ACTIONS for r in trial.predictions[a]]
    intents = [r.message for r in records if isinstance(r.message, IntentPrediction)]
    meta = trial.metadata
    grid = t_prior_grid()
    return {
        "recording": str(recording),
        "metadata": {
            **{k: meta.get(k, "") for k in ("participant", "session", "trial", "trial_name", "source")},
            "time_scale": trial.time_scale,
            "models": sorted({m.model for m in intents}),
        },
        "episodes": {**{a: len(by_action[a]) for a in ACTIONS}, "total": len(episodes), "skipped": skipped},
        "accuracy": {a: {f"{t:g}": accuracy(by_action[a], t) for t in REPORTED_T_PRIOR_S} for a in ACTIONS},
        "chance": {a: _mean_chance(by_action[a]) for a in ACTIONS},
        "accuracy_vs_t_prior": {
            "t_prior_s": [round(float(t), 6) for t in grid],
            **{a: [accuracy(by_action[a], float(t)) for t in grid] for a in ACTIONS},
        },
        "predictions": {**{a: len(trial.predictions[a]) for a in ACTIONS}, "total": len(records)},
        "compute_ms": _percentiles_ms([m.compute_ns for m in intents]),
        "compute_cpu_ms": _percentiles_ms([m.cpu_ns for m in intents if m.cpu_ns is not None]),
        "latency_ms": _percentiles_ms([(r.log_time_ns - r.message.t_ns) / trial.time_scale for r in records]),
        "plots": {"accuracy": "accuracy.png", "episodes": [f"episodes/{e.name}.png" for e in episodes]},
        "episode_list": [_episode_entry(e) for e in episodes],
    }


def _pct(value: float | None) -> str:
    return "–" if value is None else f"{100 * value:.1f} %"


def _ms(value: float | None) -> str:
    return "–" if value is None else f"{value:.3f}"


def markdown(report: dict[str, Any]) -> str:
    """The one-page summary of ``report`` (as :func:`build_report` returns it)."""
    meta, n, acc = report["metadata"], report["episodes"], report["accuracy"]
    lines = [
        f"# Live predictor report: {meta['participant']}, trial {meta['trial']} {meta['trial_name']}",
        "",
        f"Recording `{report['recording']}`.",
        "",
        "| participant | session | trial | source | model | time scale |",
        "| --- | --- | --- | --- | --- | --- |",
        f"| {meta['participant']} | {meta['session']} | {meta['trial']} ({meta['trial_name']}) "
        f"| {meta['source']} | {', '.join(meta['models']) or '–'} | {meta['time_scale']:g} |",
        "",
        f"**{n['total']} episodes**: {n['pick']} pick, {n['place']} place"
        + (f" ({n['skipped']} actions skipped: not a valid candidate)." if n["skipped"] else "."),
        "",
        "## Online accuracy",
        "",
        "The newest online prediction at t_prior before the action, within the episode.",
        "",
        "| t_prior (s) | " + " | ".join(acc["pick"]) + " | chance |",
        "| --- |" + " --- |" * (len(acc["pick"]) + 1),
        *(
            f"| {a} | " + " | ".join(_pct(v) for v in acc[a].values()) + f" | {_pct(report['chance'][a])} |"
            for a in ACTIONS
        ),
        "",
        "![accuracy against t_prior](accuracy.png)",
        "",
        "## Timing",
        "",
        f"{report['predictions']['total']} predictions ({report['predictions']['pick']} pick, "
        f"{report['predictions']['place']} place).",
        "",
        "| ms | p50 | p99 | max |",
        "| --- | --- | --- | --- |",
        *(
            f"| {label} | " + " | ".join(_ms(report[key][q]) for q in ("p50", "p99", "max")) + " |"
            for label, key in (
                ("compute (wall)", "compute_ms"),
                ("compute (the predictor's CPU)", "compute_cpu_ms"),
                ("gaze → recorder (real time)", "latency_ms"),
            )
            if key in report
        ),
        "",
        "## Episodes",
        "",
        "| # | action | chosen | duration (s) | predictions | predicted at 0 s | profile |",
        "| --- | --- | --- | --- | --- | --- | --- |",
        *(
            f"| {e['number']} | {e['action']} | {e['chosen_id']} | {e['duration_s']:.2f} "
            f"| {e['predictions']} "
            f"| {e['predicted_at_0s'] or '–'} {'✓' if e['correct_at_0s'] else '✗'} "
            f"| [{Path(e['plot']).stem}]({e['plot']}) |"
            for e in report["episode_list"]
        ),
        "",
    ]
    return "\n".join(lines)


def _plot_episode(e: OnlineEpisode, path: Path) -> None:
    t_s, ids, probabilities = profile(e)
    predicted = e.predicted_at(e.action_ns)
    verdict = "right" if predicted == e.chosen_id else "wrong"
    title = f"{e.number:02d} {e.action} of {e.chosen_id}: predicted at the action {predicted} ({verdict})"
    if e.after_mismatch:
        title += ", after a mismatch"
    start_s = (e.start_ns - e.action_ns) / NS
    plot_profile(t_s, ids, probabilities, e.chosen_id, start_s, title, path)


def write_report(recording: Path, out: Path) -> dict[str, Any]:
    """Write every file of the report to ``out`` and return its figures."""
    trial = read_trial(recording)
    episodes, skipped = cut_episodes(trial)
    report = build_report(recording, trial, episodes, skipped)
    (out / "episodes").mkdir(parents=True, exist_ok=True)
    for e in episodes:
        _plot_episode(e, out / "episodes" / f"{e.name}.png")
    curves = report["accuracy_vs_t_prior"]
    plot_accuracy(
        np.asarray(curves["t_prior_s"]),
        {a: curves[a] for a in ACTIONS},
        report["chance"],
        report["episodes"],
        paper_points(),
        out / "accuracy.png",
    )
    (out / "report.json").write_text(json.dumps(report, indent=1))
    (out / "report.md").write_text(markdown(report))
    return report


def report_main(recording: Path, out: Path) -> int:
    """``blockcopy report``: write the report of ``recording`` to ``out``; 2 when it cannot be made."""
    try:
        report = write_report(Path(recording), Path(out))
    except ReportError as err:
        log.error("report: %s", err)
        return EXIT_ERROR
    n = report["episodes"]
    log.info("report: %d episodes (%d pick, %d place) written to %s", n["total"], n["pick"], n["place"], out)
    return 0
