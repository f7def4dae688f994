"""Shared by the NatNet unit tests: the real Motive packets in tests/fixtures/natnet."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from tests.support.testdata import NATNET_FIXTURES


@pytest.fixture
def packet() -> Callable[[str], bytes]:
    """Load one fixture packet by file name."""

    def load(name: str) -> bytes:
        return (NATNET_FIXTURES / name).read_bytes()

    return load
