"""Shared by the NatNet unit tests: the real Motive packets in /work/shared/fixtures/natnet."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

FIXTURES = Path(__file__).resolve().parents[3] / ".." / "shared" / "fixtures" / "natnet"


@pytest.fixture
def packet() -> Callable[[str], bytes]:
    """Load one fixture packet by file name."""

    def load(name: str) -> bytes:
        return (FIXTURES / name).read_bytes()

    return load
