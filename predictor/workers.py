"""How many worker processes: joblib's ``n_jobs`` convention, in one place (no heavy imports, so
the processes that load recordings stay quick to start)."""

from __future__ import annotations

import os

from predictor.errors import EvaluationError


def worker_count(n_jobs: int) -> int:
    """Worker processes for ``n_jobs``: N, or -1 for one per core, -2 for all cores but one, ..."""
    if n_jobs == 0:
        raise EvaluationError("jobs 0: expected a positive count, or -1 for one per core")
    return max(1, (os.cpu_count() or 1) + 1 + n_jobs if n_jobs < 0 else n_jobs)
