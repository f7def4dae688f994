"""What a recording says about itself: the names of its metadata records and its config attachment,
the typed ``blockcopy.session`` record (:class:`SessionMetadata`) and reading them back."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.reader import make_reader

from runtime.recording.errors import RecordingError

SESSION_METADATA = "blockcopy.session"
SUMMARY_METADATA = "blockcopy.summary"
CONFIG_ATTACHMENT = "config.yaml"

#: The metadata keys every session recording carries, in the order they are written.
_SESSION_KEYS = (
    "study",
    "participant",
    "session",
    "trial",
    "trial_name",
    "seed",
    "practice",
    "source",
    "replayed_from",
    "time_scale",
    "epoch_ns",
)


@dataclass(frozen=True)
class SessionMetadata:
    """The ``blockcopy.session`` metadata record of a trial's recording, typed: written by the
    recorder (``source`` ``live`` or ``replay``), the batch simulator (``batch``) and the GAIPAT
    importer (``gaipat``), read by every tool. MCAP metadata are strings: :meth:`to_mcap` and
    :meth:`from_mcap` convert. ``extra``: a source's own keys (GAIPAT's setup, figure, steps, ...).
    """

    participant: str
    session: str = ""
    study: str = ""
    trial: int = 0
    trial_name: str = ""
    #: the trial's game seed (None: the record has none)
    seed: int | None = None
    practice: bool = False
    source: str = ""
    replayed_from: str = ""
    #: session seconds per real second; ``inf`` for the batch simulator
    time_scale: float = 1.0
    epoch_ns: int = 0
    #: the resolved session config as JSON ("" when the source has none)
    config: str = ""
    software_version: str = ""
    extra: dict[str, str] = field(default_factory=dict)

    def to_mcap(self) -> dict[str, str]:
        out = {
            "study": self.study,
            "participant": self.participant,
            "session": self.session,
            "trial": str(self.trial),
            "trial_name": self.trial_name,
            "seed": str(self.seed) if self.seed is not None else "",
            "practice": "true" if self.practice else "false",
            "source": self.source,
            "replayed_from": self.replayed_from,
            "time_scale": str(self.time_scale),
            "epoch_ns": str(self.epoch_ns),
        }
        if self.config:
            out["config"] = self.config
        return {**out, **self.extra}

    @classmethod
    def from_mcap(cls, meta: dict[str, str], path: Path | str = "<recording>") -> SessionMetadata:
        """The typed record; a missing key takes its default, a value that is not what its key
        holds raises :class:`RecordingError` naming the file and the key."""

        def number(key: str, kind: type[int] | type[float], default: float) -> Any:
            text = meta.get(key)
            if text is None:
                return kind(default)
            try:
                return kind(text)
            except ValueError as err:
                raise RecordingError(
                    f"{path}: metadata {SESSION_METADATA} {key} {text!r}: not a number"
                ) from err

        known = {*_SESSION_KEYS, "config", "software_version"}
        return cls(
            participant=meta.get("participant", ""),
            session=meta.get("session", ""),
            study=meta.get("study", ""),
            trial=number("trial", int, 0),
            trial_name=meta.get("trial_name", ""),
            seed=number("seed", int, 0) if meta.get("seed") else None,
            practice=meta.get("practice", "false").lower() == "true",
            source=meta.get("source", ""),
            replayed_from=meta.get("replayed_from", ""),
            time_scale=number("time_scale", float, 1.0),
            epoch_ns=number("epoch_ns", int, 0),
            config=meta.get("config", ""),
            software_version=meta.get("software_version", ""),
            extra={k: v for k, v in meta.items() if k not in known},
        )


def read_metadata(path: Path | str) -> dict[str, dict[str, str]]:
    """The recording's metadata records by name."""
    with open(path, "rb") as f:
        try:
            reader = make_reader(f)
            return {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        except Exception as err:
            raise RecordingError(f"{path}: not a readable MCAP file ({type(err).__name__}: {err})") from err


def read_session_metadata(path: Path | str, required: bool = True) -> SessionMetadata:
    """The recording's ``blockcopy.session`` record, typed; :class:`RecordingError` for a file that
    is not a readable recording, or has no such record when it is ``required`` (else every field
    takes its default)."""
    meta = read_metadata(path)
    if SESSION_METADATA not in meta and required:
        raise RecordingError(f"{path}: no {SESSION_METADATA} metadata: not a blockcopy recording")
    return SessionMetadata.from_mcap(meta.get(SESSION_METADATA, {}), path)
