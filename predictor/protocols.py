"""Cross-validation splits over episodes: ``kfold5`` (the paper's) and ``participant`` (held out)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray
from sklearn.model_selection import GroupKFold, KFold

from predictor.errors import EvaluationError

PROTOCOLS = ("kfold5", "participant")
Split = tuple[NDArray[np.int64], NDArray[np.int64]]


def splits(protocol: str, participants: list[str], n_folds: int = 5, seed: int = 0) -> Iterator[Split]:
    """(train, test) episode indices. ``kfold5``: shuffled 5-fold over episodes; ``participant``:
    GroupKFold by participant (at most ``n_folds`` folds), so no participant is in both."""
    n = len(participants)
    index = np.arange(n)
    if protocol == "kfold5":
        if n < n_folds:
            raise EvaluationError(f"kfold5 needs at least {n_folds} episodes, got {n}")
        yield from KFold(n_folds, shuffle=True, random_state=seed).split(index)
    elif protocol == "participant":
        groups = np.asarray(participants)
        n_groups = len(set(participants))
        if n_groups < 2:
            raise EvaluationError(f"participant protocol needs at least 2 participants, got {n_groups}")
        yield from GroupKFold(min(n_folds, n_groups)).split(index, groups=groups)
    else:
        raise EvaluationError(f"unknown protocol {protocol!r}, expected one of {list(PROTOCOLS)}")
