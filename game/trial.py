"""A trial's random set-up: the pattern and the pre-completed cells, drawn from the trial's seed."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from game.blocks import N_BLOCK_TYPES, N_ORIENTATIONS
from game.params import GameParams


@dataclass(frozen=True)
class TrialSetup:
    """The pattern (row-major, one entry per cell) and which cells start complete."""

    cell_types: tuple[int, ...]
    cell_orientations: tuple[int, ...]
    pre_completed: frozenset[int]

    @classmethod
    def generate(cls, params: GameParams, rng: np.random.Generator) -> TrialSetup:
        """An even count of each type in random positions, each cell in a random orientation."""
        per_type = params.n_cells // N_BLOCK_TYPES
        types = rng.permutation(np.repeat(np.arange(N_BLOCK_TYPES), per_type))
        orientations = rng.integers(0, N_ORIENTATIONS, size=params.n_cells)
        done = rng.choice(params.n_cells, size=params.pre_completed, replace=False)
        return cls(
            cell_types=tuple(int(t) for t in types),
            cell_orientations=tuple(int(o) for o in orientations),
            pre_completed=frozenset(int(i) for i in done),
        )
