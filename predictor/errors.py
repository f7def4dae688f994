"""The predictor's exceptions: one base, small subclasses whose messages carry the bad values."""

from __future__ import annotations


class PredictorError(Exception):
    """Base of every error the predictor raises."""


class DatasetError(PredictorError):
    """A recording whose content cannot be turned into episodes (missing channel, bad events)."""


class ModelFileError(PredictorError):
    """A saved model that is not ours, was altered, or comes from incompatible library versions."""


class EvaluationError(PredictorError):
    """An evaluation that cannot run as asked (unknown protocol, too few participants or episodes)."""
