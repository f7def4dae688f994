"""Clock offsets applied when a recording is read.

Every role stamps its samples with its session clock, which includes the offset it last measured
from the launcher's host (:mod:`runtime.clocksync`), and publishes each measurement as a
:class:`ClockOffset` that the recorder stores. Samples a role stamped before a measurement (before
its first one: with no offset at all) are off by the difference. Reading a recording, each role's
``t_ns`` is moved to the launcher's clock: ``t + (offset(t) - applied) * time_scale``, where
``applied`` is the offset the role used then (known from the order the recorder wrote the
messages in and, next to a measurement, from the sample's lag) and ``offset(t)`` interpolates
the role's measurements linearly (constant outside them). The recorder's own receive times
(``log_time_ns``) are corrected the same way. Only ``t_ns`` moves: other session times a message
carries (``at_ns``, segment bounds) keep what their producer stamped.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import msgspec
import numpy as np

from runtime.messages import ClockOffset
from runtime.recording import RecordedMessage, read_messages, read_metadata

RECORDER = "recorder"
#: Within this (session ns) of a measurement, the lag, not the write order, tells which offset
#: stamped a sample (measurements are seconds apart).
BOUNDARY_NS = 1_000_000_000


@dataclass
class RoleTimeline:
    """One role's offset measurements, in session time."""

    times_ns: list[int] = field(default_factory=list)
    offsets_ns: list[int] = field(default_factory=list)
    first_previous_ns: int = 0

    def add(self, m: ClockOffset) -> None:
        if not self.times_ns:
            self.first_previous_ns = m.previous_offset_ns
        i = bisect_right(self.times_ns, m.t_ns)
        self.times_ns.insert(i, m.t_ns)
        self.offsets_ns.insert(i, m.offset_ns)

    def offset_at(self, t_ns: int) -> float:
        """The measured offset at ``t_ns``, interpolated; the nearest one outside the measurements."""
        i = bisect_right(self.times_ns, t_ns)
        if i == 0:
            return float(self.offsets_ns[0])
        if i == len(self.times_ns):
            return float(self.offsets_ns[-1])
        t0, t1 = self.times_ns[i - 1], self.times_ns[i]
        o0, o1 = self.offsets_ns[i - 1], self.offsets_ns[i]
        return o0 + (o1 - o0) * (t_ns - t0) / (t1 - t0)


@dataclass
class ClockCorrection:
    """Built from a recording's messages in write order; corrects them in one pass."""

    time_scale: float
    timelines: dict[str, RoleTimeline] = field(default_factory=dict)
    owners: dict[str, str] = field(default_factory=dict)  # data key → role that publishes it

    @classmethod
    def from_records(cls, records: Sequence[RecordedMessage], time_scale: float) -> ClockCorrection:
        fix = cls(time_scale)
        for rec in records:
            m = rec.message
            if isinstance(m, ClockOffset):
                fix.timelines.setdefault(m.role, RoleTimeline()).add(m)
                for key in (rec.key, *m.keys):
                    fix.owners[key] = m.role
        return fix

    def owner(self, key: str) -> str | None:
        role = self.owners.get(key)
        if role is None:
            parts = key.split("/")
            role = parts[2] if len(parts) == 4 else None
        return role if role in self.timelines else None

    def shift_ns(self, role: str, t_ns: int, applied_ns: int) -> int:
        """How far ``t_ns``, stamped with offset ``applied_ns``, is from the launcher's clock."""
        line = self.timelines[role]
        rough_ns = t_ns + (line.offsets_ns[0] - applied_ns) * self.time_scale  # for interpolation only
        return round((line.offset_at(round(rough_ns)) - applied_ns) * self.time_scale)

    def apply(self, records: Sequence[RecordedMessage]) -> list[RecordedMessage]:
        """``records`` in the recorder's write order, corrected, sorted by corrected log time."""
        logs_ns = self._log_times(records)
        marks: dict[str, list[tuple[int, ClockOffset]]] = {}
        for rec, log_ns in zip(records, logs_ns, strict=True):
            if isinstance(rec.message, ClockOffset):
                marks.setdefault(rec.message.role, []).append((log_ns, rec.message))
        for role_marks in marks.values():
            role_marks.sort(key=lambda lm: lm[0])
        by_steps = self._offsets_by_step(records, logs_ns, marks)
        applied = {role: line.first_previous_ns for role, line in self.timelines.items()}
        out = []
        for index, (rec, log_ns) in enumerate(zip(records, logs_ns, strict=True)):
            m = rec.message
            if isinstance(m, ClockOffset):
                applied[m.role] = m.offset_ns  # it was stamped after its offset was applied
            role = self.owner(rec.key)
            if role is not None:
                used = applied[role]
                if index in by_steps:
                    used = by_steps[index]
                elif not isinstance(m, ClockOffset):
                    used = self._offset_used(marks[role], m.t_ns, log_ns, used)
                m = msgspec.structs.replace(m, t_ns=m.t_ns + self.shift_ns(role, m.t_ns, used))
            out.append(replace(rec, message=m, publish_time_ns=m.t_ns, log_time_ns=log_ns))
        out.sort(key=lambda r: r.log_time_ns)
        return out

    def _log_times(self, records: Sequence[RecordedMessage]) -> list[int]:
        """The recorder's receive times on the launcher's clock."""
        if RECORDER not in self.timelines:
            return [rec.log_time_ns for rec in records]
        applied = self.timelines[RECORDER].first_previous_ns
        out = []
        for rec in records:
            if isinstance(rec.message, ClockOffset) and rec.message.role == RECORDER:
                applied = rec.message.offset_ns
            out.append(rec.log_time_ns + self.shift_ns(RECORDER, rec.log_time_ns, applied))
        return out

    def _offsets_by_step(
        self,
        records: Sequence[RecordedMessage],
        logs_ns: Sequence[int],
        marks: dict[str, list[tuple[int, ClockOffset]]],
    ) -> dict[int, int]:
        """The offset that stamped each sample of a regular stream next to a measurement, from the
        stream itself: in ``seq`` order its ``t_ns`` step by a steady period, and jump by the clock's
        step where the offset changed. Unlike the lag, this holds however long a sample took to
        arrive (a loaded machine delays some by more than half a step). Streams too irregular for
        the step to stand out are left to :meth:`_offset_used`. Returns record index → offset."""
        near: dict[tuple[str, int, str], list[int]] = {}  # (role, mark, key) → records next to it
        mark_logs = {role: [log_ns for log_ns, _ in rm] for role, rm in marks.items()}
        for index, (rec, log_ns) in enumerate(zip(records, logs_ns, strict=True)):
            role = self.owner(rec.key)
            if role is None or role not in mark_logs or isinstance(rec.message, ClockOffset):
                continue
            logs = mark_logs[role]
            i = bisect_right(logs, log_ns)
            for k in (i - 1, i):
                if 0 <= k < len(logs) and abs(log_ns - logs[k]) <= BOUNDARY_NS:
                    near.setdefault((role, k, rec.key), []).append(index)
        decided: dict[int, int] = {}
        for (role, k, _), indices in near.items():
            mark = marks[role][k][1]
            step = (mark.offset_ns - mark.previous_offset_ns) * self.time_scale
            if len(indices) < 8 or step == 0:
                continue
            indices.sort(key=lambda i: records[i].message.seq)
            seq = np.array([records[i].message.seq for i in indices], dtype=np.float64)
            t = np.array([records[i].message.t_ns for i in indices], dtype=np.float64)
            dseq, dt = np.diff(seq), np.diff(t)
            if np.any(dseq <= 0):
                continue  # repeated seq: not one publisher's stream
            period = float(np.median(dt / dseq))
            residual = dt - period * dseq  # zero but for jitter, and the step where the clock stepped
            jitter = float(np.median(np.abs(residual)))
            j = int(np.argmin(np.abs(residual - step)))
            if abs(step) <= 8 * jitter or abs(residual[j] - step) >= abs(step) / 4:
                continue  # no step stands out of this stream's own spread
            for n, i in enumerate(indices):
                decided[i] = mark.previous_offset_ns if n <= j else mark.offset_ns
        return decided

    def _offset_used(
        self, marks: list[tuple[int, ClockOffset]], t_ns: int, log_ns: int, by_order_ns: int
    ) -> int:
        """The offset that stamped ``t_ns``. The write order tells, except next to a measurement:
        a sample stamped just before the clock stepped may be published just after the
        measurement, or the reverse. There, the sample's lag (receive time − ``t_ns``) beside the
        measurement's own lag tells: a sample stamped before the step is off by the step."""
        if not marks:
            return by_order_ns
        i = bisect_right([lm[0] for lm in marks], log_ns)
        near = min(marks[max(0, i - 1) : i + 1], key=lambda lm: abs(lm[0] - log_ns))
        mark_log_ns, mark = near
        if abs(log_ns - mark_log_ns) > BOUNDARY_NS:
            return by_order_ns
        residual = (t_ns - mark.t_ns) - (log_ns - mark_log_ns)
        step = (mark.offset_ns - mark.previous_offset_ns) * self.time_scale
        return mark.previous_offset_ns if abs(residual + step) < abs(residual) else mark.offset_ns


def read_corrected(path: Path | str) -> list[RecordedMessage]:
    """Every message of a recording with each role's times on the launcher's clock."""
    records = list(read_messages(path, log_time_order=False))
    session = read_metadata(path).get("blockcopy.session", {})
    scale = float(session.get("time_scale", "1.0"))
    return ClockCorrection.from_records(records, scale).apply(records)
