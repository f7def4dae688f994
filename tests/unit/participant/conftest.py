"""Fixtures of the participant tests: one shared simulated session (it takes a few seconds)."""

from __future__ import annotations

import pytest
from participant_session import TrialRun, play_people


@pytest.fixture(scope="session")
def sixteen_people() -> list[TrialRun]:
    """16 simulated people, one trial each (the paper had 16 people, three trials each)."""
    return play_people(16, 1)
