"""The game package's exceptions: one base, small subclasses."""

from __future__ import annotations


class GameError(Exception):
    """Base of every error raised by the ``game`` package."""


class GameParamsError(GameError, ValueError):
    """A game parameter out of range; the message names the field, its value and what was expected."""
