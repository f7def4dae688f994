"""``blockcopy assist-compare``: the follow-up study (obedient, rebellious, random, no assistance),
simulated, measured and compared.

The same simulated participants, with the same seeds and trials, play once under each policy
(``blockcopy simulate --assist POLICY``). Each trial's recording gives its measures (completion
time, pick and place durations, rotate presses, mismatches, the participant's corrections against
the robot, how often the robot acted and how often on the participant's true intent). Each
participant's mean under a policy is compared with their mean without assistance by a paired
test (Wilcoxon signed-rank, as the durations of a within-participant study are compared).
"""

from __future__ import annotations

import json
import math
import statistics
from bisect import bisect_left
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from runtime import keys
from runtime.recording import TrialRecording, find_recordings
from runtime.streams import Stream

POLICIES = ("off", "obey", "rebel", "random")
#: The measures compared, with their labels (the table's rows).
MEASURES = {
    "completion_s": "trial completion (s)",
    "pick_s": "pick duration, median (s)",
    "place_s": "place duration, median (s)",
    "rotates": "rotate presses",
    "mismatches": "mismatches",
    "corrections": "corrections against the robot",
    "commands": "robot actions (commands)",
    "on_intent": "robot actions on the true intent (share)",
}
STREAMS: tuple[Stream[Any], ...] = (
    keys.GAME_EVENTS,
    keys.ASSIST_COMMAND,
    keys.PARTICIPANT_TIP,
    keys.PARTICIPANT_RESPONSE,
)


@dataclass(frozen=True)
class TrialMeasures:
    """What one trial's recording shows."""

    participant: str
    trial: str
    completed: bool
    completion_s: float
    pick_s: float
    place_s: float
    rotates: int
    mismatches: int
    corrections: int
    commands: int
    on_intent: float  # share of the commands aimed at the participant's own target (nan: none)


def _intent_at(segments: list[tuple[int, int, str]], ends: list[int], t_ns: int) -> str | None:
    """The participant's target at ``t_ns``: that of the reach under way, else of the next one
    (``ends``: the segments' end times, in order)."""
    i = bisect_left(ends, t_ns)
    return segments[i][2] if i < len(segments) else None


def measure_trial(path: Path) -> TrialMeasures:
    rec = TrialRecording.open(path, STREAMS)
    meta = rec.metadata
    events = rec.of(keys.GAME_EVENTS)
    start = next((e.t_ns for e in events if e.kind == "trial_start"), events[0].t_ns if events else 0)
    done = next((e.t_ns for e in events if e.kind == "trial_complete"), None)
    last = events[-1].t_ns if events else start
    picks, places = [], []
    since, paused_at, paused_ns = start, None, 0
    for e in events:
        if e.kind == "paused":
            paused_at = e.t_ns
        elif e.kind == "resumed" and paused_at is not None:  # a pause is no part of the action
            held = e.t_ns - paused_at
            since, paused_ns, paused_at = min(e.t_ns, since + held), paused_ns + held, None
        elif e.kind == "pick":
            picks.append((e.t_ns - since) / 1e9)
            since = e.t_ns
        elif e.kind in ("place", "mismatch"):
            places.append((e.t_ns - since) / 1e9)
            since = e.t_ns
    segments = sorted(
        (s.start_ns, s.end_ns, s.target_id) for s in rec.of(keys.PARTICIPANT_TIP) if s.target_id is not None
    )
    acted = [c for c in rec.of(keys.ASSIST_COMMAND) if c.target_id is not None]
    ends = [end for _, end, _ in segments]
    on_intent = [c.target_id == _intent_at(segments, ends, c.t_ns) for c in acted]
    return TrialMeasures(
        participant=meta.participant,
        trial=meta.trial_name,
        completed=done is not None,
        completion_s=((done if done is not None else last) - start - paused_ns) / 1e9,  # pauses out
        pick_s=statistics.median(picks) if picks else math.nan,
        place_s=statistics.median(places) if places else math.nan,
        rotates=sum(e.kind == "rotate" for e in events),
        mismatches=sum(e.kind == "mismatch" for e in events),
        corrections=len(rec.of(keys.PARTICIPANT_RESPONSE)),
        commands=len(acted),
        on_intent=sum(on_intent) / len(on_intent) if on_intent else math.nan,
    )


def measure_study(root: Path) -> list[TrialMeasures]:
    """Every trial under ``root`` except practice trials."""
    out = []
    for path in find_recordings([root]):
        m = measure_trial(path)
        if m.trial != "practice":
            out.append(m)
    return out


def _participant_means(trials: Sequence[TrialMeasures], measure: str) -> dict[str, float]:
    by: dict[str, list[float]] = {}
    for t in trials:
        value = float(getattr(t, measure))
        if not math.isnan(value):
            by.setdefault(t.participant, []).append(value)
    return {p: statistics.fmean(v) for p, v in by.items()}


def paired_test(a: Sequence[float], b: Sequence[float]) -> float:
    """Two-sided p of the Wilcoxon signed-rank test of ``a`` against ``b`` (nan: nothing differs)."""
    from scipy.stats import wilcoxon

    diffs = [x - y for x, y in zip(a, b, strict=True)]
    if len(diffs) < 2 or all(abs(d) < 1e-12 for d in diffs):
        return math.nan
    return float(wilcoxon(a, b).pvalue)


def compare(studies: dict[str, list[TrialMeasures]], baseline: str = "off") -> dict[str, Any]:
    """Per measure and policy: the mean over participants, the mean paired difference from
    ``baseline`` and the paired test's p (participants present under both)."""
    table: dict[str, Any] = {}
    for measure in MEASURES:
        row: dict[str, Any] = {}
        base = _participant_means(studies.get(baseline, []), measure)
        for policy, trials in studies.items():
            means = _participant_means(trials, measure)
            cell: dict[str, Any] = {
                "mean": statistics.fmean(means.values()) if means else math.nan,
                "participants": len(means),
            }
            shared = sorted(set(means) & set(base))
            if policy != baseline and shared:
                a, b = [means[p] for p in shared], [base[p] for p in shared]
                cell["diff"] = statistics.fmean(x - y for x, y in zip(a, b, strict=True))
                cell["p"] = paired_test(a, b)
            row[policy] = cell
        table[measure] = row
    incomplete = {p: sum(not t.completed for t in trials) for p, trials in studies.items()}
    return {"baseline": baseline, "measures": table, "incomplete": incomplete}


def _fmt(x: float, digits: int = 2) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def markdown(result: dict[str, Any], policies: Sequence[str]) -> str:
    """The comparison as a Markdown table: mean (difference from the baseline, p)."""
    base = result["baseline"]
    lines = [
        "| measure | " + " | ".join(policies) + " |",
        "| --- | " + " | ".join("---" for _ in policies) + " |",
    ]
    for measure, label in MEASURES.items():
        cells = []
        for policy in policies:
            cell = result["measures"][measure].get(policy)
            if cell is None:
                cells.append("")
                continue
            text = _fmt(cell["mean"])
            if policy != base and "diff" in cell:
                p = cell["p"]
                shown = "< 0.001" if isinstance(p, float) and p < 0.001 else _fmt(p, 3)
                text += f" ({cell['diff']:+.2f}, p {shown})"
            cells.append(text)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    inc = result["incomplete"]
    lines.append("")
    lines.append("Incomplete trials: " + ", ".join(f"{p} {inc.get(p, 0)}" for p in policies) + ".")
    return "\n".join(lines) + "\n"


def plot(studies: dict[str, list[TrialMeasures]], out: Path) -> Path:
    """Each participant's mean completion time under each policy, joined by a line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    policies = list(studies)
    means = {p: _participant_means(studies[p], "completion_s") for p in policies}
    fig, ax = plt.subplots(figsize=(6, 4))
    people = sorted(set().union(*(m.keys() for m in means.values())))
    for person in people:
        ys = [means[p].get(person, math.nan) for p in policies]
        ax.plot(range(len(policies)), ys, color="0.7", linewidth=0.8)
    for i, p in enumerate(policies):
        vals = list(means[p].values())
        ax.boxplot([vals], positions=[i], widths=0.35, showfliers=False)
    ax.set_xticks(range(len(policies)), policies)
    ax.set_ylabel("trial completion time (s), participant mean")
    ax.set_title("Simulated participants under each assistance policy")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def compare_main(
    participants: int,
    trials: int,
    seed: int,
    out: Path,
    config: Path | None,
    workers: int | None,
    policies: Sequence[str] = POLICIES,
) -> int:
    """Simulate the study under each policy (skipping a policy whose folder is already complete),
    then measure, compare and write ``comparison.md``, ``comparison.json`` and ``completion.png``."""
    from blockcopy.simulate.command import simulate_main

    studies: dict[str, list[TrialMeasures]] = {}
    for policy in policies:
        root = out / policy
        done = root / "DONE"
        made_by = f"participants {participants} trials {trials} seed {seed} config {config}\n"
        if not done.exists() or done.read_text() != made_by:
            status = simulate_main(participants, trials, seed, root, config, False, workers, assist=policy)
            if status == 2:
                return 2
            done.write_text(made_by)
        studies[policy] = measure_study(root)
    result = compare(studies)
    (out / "comparison.json").write_text(
        json.dumps({**result, "trials": {p: [asdict(t) for t in ts] for p, ts in studies.items()}}, indent=1)
    )
    table = markdown(result, list(policies))
    (out / "comparison.md").write_text(table)
    plot(studies, out / "completion.png")
    print(table)
    return 0
