"""Files that are not what they claim, for the tools that read recordings (replay, report, ...)."""

from __future__ import annotations

from pathlib import Path

from mcap.writer import Writer

#: Every kind :func:`write_bad_file` makes.
KINDS = ["missing", "directory", "empty", "text", "random bytes", "another program's MCAP", "cut in half"]


def foreign_mcap(path: Path) -> None:
    """A valid MCAP file from some other program: one JSON channel, no blockcopy metadata."""
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start()
        schema = writer.register_schema("Thing", "jsonschema", b"{}")
        channel = writer.register_channel("/thing", "json", schema)
        writer.add_message(channel, 1, b"{}", 1)
        writer.finish()


def write_bad_file(path: Path, kind: str, recording: Path) -> None:
    """Put a file of ``kind`` (one of :data:`KINDS`) at ``path``; ``cut in half`` halves
    ``recording``, a good one."""
    if kind == "directory":
        path.mkdir()
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "text":
        path.write_text("not a recording\n")
    elif kind == "random bytes":
        path.write_bytes(bytes(range(256)) * 40)
    elif kind == "another program's MCAP":
        foreign_mcap(path)
    elif kind == "cut in half":
        whole = recording.read_bytes()
        path.write_bytes(whole[: len(whole) // 2])
    elif kind != "missing":
        raise ValueError(f"no bad file of kind {kind!r}; kinds: {KINDS}")
