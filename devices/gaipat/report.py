"""What an import did: the recordings written, everything skipped and everything repaired, with file
and line."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from devices.gaipat.recording import ImportedFigure
from devices.gaipat.tables import Fault


@dataclass
class ImportReport:
    dataset: Path
    out: Path
    imported: list[ImportedFigure] = field(default_factory=list)
    skipped: list[Fault] = field(default_factory=list)
    repaired: list[Fault] = field(default_factory=list)
    seconds: float = 0.0

    def add(self, faults: list[Fault]) -> None:
        """File each fault under ``skipped`` or ``repaired``, by its kind."""
        self.skipped += [f for f in faults if f.kind == "skipped"]
        self.repaired += [f for f in faults if f.kind == "repaired"]

    @property
    def participants(self) -> list[str]:
        return list(dict.fromkeys(f.participant for f in self.imported))

    def _figure_line(self, f: ImportedFigure) -> str:
        n = f.messages
        events = ", ".join(f"{k} {c}" for k, c in sorted(f.events.items()))
        return (
            f"  {f.path.relative_to(self.out)}: table gaze {n.get('fusion/gaze', 0)}"
            f" ({f.gaze_without_data['table']} without gaze), screen gaze {n.get('screen/gaze', 0)}"
            f" ({f.gaze_without_data['screen']} without gaze), states {n.get('game/state', 0)};"
            f" events: {events}"
        )

    def lines(self) -> list[str]:
        no_gaze = sum(sum(f.gaze_without_data.values()) for f in self.imported)
        head = (
            f"GAIPAT {self.dataset} -> {self.out}: {len(self.imported)} recordings of"
            f" {len(self.participants)} participants in {self.seconds:.1f} s;"
            f" {no_gaze} gaze samples without gaze kept as valid=false; {len(self.skipped)} skipped,"
            f" {len(self.repaired)} repaired"
        )
        out = [head, "imported:"]
        out += [self._figure_line(f) for f in self.imported]
        out.append(f"skipped ({len(self.skipped)}):")
        out += [f"  {fault}" for fault in self.skipped]
        out.append(f"repaired ({len(self.repaired)}):")
        out += [f"  {fault}" for fault in self.repaired]
        return out
