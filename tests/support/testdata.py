"""Where the tests find their data: the NatNet packets committed under tests/fixtures, and the
GAIPAT dataset, which is not redistributed here (LGPL-2.1) and is looked for outside the clone."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
NATNET_FIXTURES = REPO / "tests" / "fixtures" / "natnet"

GAIPAT_ENV = "BLOCKCOPY_GAIPAT_DIR"
GAIPAT_BESIDE_REPO = REPO.parent / "shared" / "data" / "gaipat"
GAIPAT_URL = "https://gricad-gitlab.univ-grenoble-alpes.fr/eyesofcobot/gaipat"


def gaipat_dir() -> Path:
    """``$BLOCKCOPY_GAIPAT_DIR`` when set (an explicit choice is never overridden), else
    ``../shared/data/gaipat`` beside the repository; the path may not exist."""
    chosen = os.environ.get(GAIPAT_ENV)
    return Path(chosen) if chosen else GAIPAT_BESIDE_REPO


def is_gaipat(path: Path) -> bool:
    """The dataset's layout: ``setup/`` and ``participants/`` folders."""
    return (path / "setup").is_dir() and (path / "participants").is_dir()


GAIPAT_DIR = gaipat_dir()

#: Mark a test module or test that reads GAIPAT: skipped, saying how to get it, when it is absent.
requires_gaipat = pytest.mark.skipif(
    not is_gaipat(GAIPAT_DIR),
    reason=(
        f"the GAIPAT data are not at {GAIPAT_DIR} (expected setup/ and participants/ there): "
        f"clone the public dataset from {GAIPAT_URL} and set {GAIPAT_ENV} to its folder"
    ),
)
