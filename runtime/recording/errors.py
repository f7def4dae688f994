"""The recording package's one exception."""

from __future__ import annotations


class RecordingError(Exception):
    """A file that is not a readable blockcopy recording, or a message a recording cannot hold; the
    message names the file and what was wrong."""
