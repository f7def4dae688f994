"""How many pick windows end before their episode starts, per t_prior: where the fixed context is newer.

    .venv/bin/python tools/context_age.py RECORDINGS_DIR [--t-prior 0 0.5 1 2]

A pick episode runs from the previous action (the trial's start, or the last place) to the pick,
and its context (the open cells; GAIPAT's step ranks) is the state just before the pick, used at
every t_prior. A window ending ``t_prior`` before the pick and before the episode's start would
have seen an older state: on GAIPAT, one more open step (the one the last place completed). This
prints, per t_prior, how many of the pick episodes' windows that concerns.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from predictor.episodes import load_dataset


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recordings", type=Path)
    parser.add_argument("--t-prior", nargs="+", type=float, default=[0.0, 0.5, 1.0, 2.0])
    args = parser.parse_args()
    dataset = load_dataset([args.recordings])
    episodes = dataset.of("pick")
    rate_hz = dataset.rate_hz
    duration_s = np.array([(e.action_index - e.start_index) / rate_hz for e in episodes])
    print(
        f"{len(episodes)} pick episodes, from the previous action to the pick: mean "
        f"{duration_s.mean():.2f} s, median {np.median(duration_s):.2f} s"
    )
    for t in args.t_prior:
        n = int((duration_s < t).sum())
        share = n / len(episodes)
        print(f"t_prior {t:g} s: {n} of {len(episodes)} windows end before their episode start ({share:.1%})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
