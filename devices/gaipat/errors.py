"""The GAIPAT importer's exceptions: one base, small subclasses."""

from __future__ import annotations


class GaipatError(Exception):
    """Base of every error raised by the ``devices.gaipat`` package."""


class LayoutError(GaipatError):
    """The directory does not have the dataset's layout; the message names the path and what is missing."""


class RowError(GaipatError, ValueError):
    """One CSV row that cannot be read; the message names the column and the bad value."""
