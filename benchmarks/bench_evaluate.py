"""Time the whole evaluation of a 16 x 3 study, and the fast sweep against a naive per-window loop.

Also prints where the time goes: reading a recording (our file-order reader against the mcap
library's, the predictor's three channels) and one kfold5 place fold on one core (each model's
fit and its scoring over the whole sweep, and the SVM's matrix-product rate).

    .venv/bin/python benchmarks/bench_evaluate.py [RECORDINGS_DIR] [--out DIR] [--only PART ...]

Without RECORDINGS_DIR a synthetic study (tests/support/predictor_synthetic.py) is written to
a temporary directory first (not timed). Parts (all by default): ``whole`` (the evaluation of
both protocols), ``saved`` (models trained on every episode, then ``evaluate --model``: its
wall time per episode against the cross-validation's), ``naive`` (the place SVM per window
against the fast path), ``reading`` (one recording), ``breakdown`` (one kfold5 place fold on one
core, per model).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def synthetic_study(root: Path) -> Path:
    sys.path.insert(0, str(REPO))  # a script: the repository is not on its path
    from tests.support.predictor_synthetic import write_study

    write_study(root, participants=16, trials=3, seed=0)
    return root


def naive_vs_fast(recordings: Path, n_episodes: int = 15) -> tuple[float, float]:
    """Seconds per (episode, shift) of the place SVM: sklearn per window, and the batched fast path."""
    from predictor.episodes import load_dataset
    from predictor.evaluate import score_sweep
    from predictor.models import FeatureParams, make_model
    from predictor.rows import build_rows

    ds = load_dataset([recordings])
    rows = build_rows(ds, "place", 300, 300)
    train = rows.rows_of(np.arange(n_episodes, len(rows.episodes)))
    test = rows.rows_of(np.arange(n_episodes))
    svm = make_model("svm", "place", FeatureParams()).fit(rows.X(0, train), rows.y[train])
    t0 = time.perf_counter()
    for shift in range(0, 301, 10):  # every 10th shift, per episode: what a naive loop does
        X = rows.X(shift, test)
        for e in range(n_episodes):
            svm.predict_proba(X[rows.episode[test] == e])
    naive = (time.perf_counter() - t0) / (31 * n_episodes)
    t0 = time.perf_counter()
    score_sweep(rows, test, {"svm": svm}, 301)
    fast = (time.perf_counter() - t0) / (301 * n_episodes)
    return naive, fast


def reading(recordings: Path) -> tuple[float, float]:
    """Median seconds per recording to read and decode the gaze, state and event channels: our
    file-order reader, and the mcap library's own file-order iteration."""
    from mcap.reader import make_reader

    from runtime.messages import MESSAGE_TYPES, SCHEMA_PREFIX, decode
    from runtime.recording import channel_topics, find_recordings, read_messages

    ours, library = [], []
    wanted = ("/fusion/gaze", "/game/state", "/game/events")
    for path in find_recordings([recordings]):
        topics = [t for t in channel_topics(path) or [] if t.endswith(wanted)]
        t0 = time.perf_counter()
        n_ours = sum(1 for _ in read_messages(path, topics, log_time_order=False))
        t1 = time.perf_counter()
        with path.open("rb") as f:
            n_lib = 0
            for schema, _, m in make_reader(f).iter_messages(topics=topics, log_time_order=False):
                assert schema is not None
                decode(m.data, MESSAGE_TYPES[schema.name[len(SCHEMA_PREFIX) :]])
                n_lib += 1
        t2 = time.perf_counter()
        assert n_ours == n_lib, (path, n_ours, n_lib)
        ours.append(t1 - t0)
        library.append(t2 - t1)
    return float(np.median(ours)), float(np.median(library))


def fold_breakdown(recordings: Path, action: str = "place") -> None:
    """The first kfold5 fold of ``action`` on one core (as in a worker): fit and sweep time per model."""
    from threadpoolctl import threadpool_limits

    from predictor.cli import resolve_gap_fill, resolve_sigma_mm
    from predictor.episodes import load_dataset
    from predictor.evaluate import BATCH_FLOATS, EvalConfig, plan
    from predictor.fast import CHUNK_ROWS, FastCalibratedSVC
    from predictor.models import MODELS, FeatureParams, fit_model, single_openmp
    from predictor.rows import build_rows
    from predictor.scoring import SweepScorer

    ds = load_dataset([recordings])
    params = FeatureParams(sigma_mm=resolve_sigma_mm(None, ds), gap_fill=resolve_gap_fill(None, ds))
    config = EvalConfig(params)
    rows = build_rows(ds, action, params.window, config.max_shift)
    train_eps, test_eps = plan(ds, rows, "kfold5", config).folds[0]
    train, test = rows.rows_of(train_eps), rows.rows_of(test_eps)
    n_shifts = config.max_shift + 1
    width = rows.segments.shape[1] * rows.window + rows.extra.shape[1]
    batch = max(1, BATCH_FLOATS // (len(test) * width))
    with threadpool_limits(limits=1), single_openmp():
        models, fit_s = {}, {}
        X, y, groups = rows.X(0, train), rows.y[train], rows.episode[train]
        for name in MODELS:
            t0 = time.perf_counter()
            models[name] = fit_model(name, action, params, X, y, groups, config.seed)
            fit_s[name] = time.perf_counter() - t0
        scorer = SweepScorer(rows, test, models)
        print(
            f"one kfold5 {action} fold, one core: {len(train)} training rows, "
            f"{len(test)} test rows x {n_shifts} shifts"
        )
        for name in MODELS:
            t0 = time.perf_counter()
            for first in range(0, n_shifts, batch):
                scorer.scores(range(first, min(first + batch, n_shifts)), names=(name,))
            score_s = time.perf_counter() - t0
            print(f"  {name:8s} fit {fit_s[name]:5.2f} s  sweep {score_s:5.2f} s (with its features)")
        svm = FastCalibratedSVC.from_fitted(models["svm"][-1])
        sweep = next(v for v in scorer.sweeps.values() if v is not None)
        feats = np.vstack([sweep.at(shift) for shift in range(40)])  # 40 shifts of the test rows
        chunk = svm.augment(feats[:CHUNK_ROWS])  # the fast path's unit of work
        pair = svm.pairs[0]
        times = []
        for _ in range(7):
            t0 = time.perf_counter()
            k = chunk @ pair.support_aug
            times.append(time.perf_counter() - t0)
        flops = 2 * k.shape[0] * chunk.shape[1] * k.shape[1]
        print(
            f"  svm kernel product {k.shape[0]} x {chunk.shape[1]} x {k.shape[1]}: "
            f"{flops / float(np.median(times)) / 1e9:.0f} GFLOP/s (float32, median of 7)"
        )
        _svm_structure(models["svm"][-1], svm, feats)


def _svm_structure(calibrated: Any, svm: Any, feats: np.ndarray) -> None:
    """Two ways the SVM's product could be cheaper: a low rank of its support vectors (an exact
    smaller product), and the chunk size of the fast path (its passes over the kernel in cache)."""
    import predictor.fast as fast

    sv = calibrated.calibrated_classifiers_[0].estimator.support_vectors_
    s = np.linalg.svd(sv, compute_uv=False)
    tail = np.sqrt(np.cumsum((s**2)[::-1])[::-1] / np.sum(s**2))
    beyond = ", ".join(f"{r}: {tail[r]:.3f}" for r in (50, 100, 200, 250) if r < len(tail))
    print(f"  support vectors {sv.shape}: relative norm beyond the first r singular values ({beyond})")
    default = fast.CHUNK_ROWS
    try:
        for rows in (1024, default):
            fast.CHUNK_ROWS = rows
            times = []
            for _ in range(3):
                t0 = time.perf_counter()
                svm.proba(feats)
                times.append(time.perf_counter() - t0)
            print(f"  svm on {len(feats)} rows in chunks of {rows}: {np.median(times):.2f} s (median of 3)")
    finally:
        fast.CHUNK_ROWS = default


PARTS = ("whole", "saved", "naive", "reading", "breakdown")


def whole(root: Path, out: Path) -> tuple[int, float]:
    """The whole evaluation (both protocols, every model, the gap comparison): status and seconds."""
    from predictor.cli import evaluate_main

    t0 = time.perf_counter()
    status = evaluate_main([root], out, "both", None)
    total = time.perf_counter() - t0
    report = json.loads((out / "report.json").read_text())
    print(f"whole evaluation (both protocols, 301 shifts, all models, gap comparison): {total:.1f} s")
    print("timing_s:", json.dumps(report["timing_s"]))
    for p, by_action in report["protocols"].items():
        for a, block in by_action.items():
            t = block["timing_s"]
            print(f"  {p:11s} {a:5s} fit {t['fit']:6.1f} s  score {t['score']:6.1f} s")
    return status, total


def saved(root: Path, out: Path) -> int:
    """``train`` on every episode, then ``evaluate --model``, against one protocol's cross-validation
    (kfold5, no gap comparison): wall seconds per episode of each."""
    from predictor.cli import evaluate_main, train_main
    from predictor.episodes import load_dataset

    n_eps = sum(len(load_dataset([root]).of(a)) for a in ("pick", "place"))
    t0 = time.perf_counter()
    status = evaluate_main([root], out / "kfold5", "kfold5", None, compare_gaps=False)
    cv_s = time.perf_counter() - t0
    status |= train_main([root], out / "model")
    t0 = time.perf_counter()
    status |= evaluate_main([root], out / "scored", "both", out / "model")
    model_s = time.perf_counter() - t0
    print(
        f"per episode ({n_eps} episodes): evaluate --model {model_s / n_eps * 1e3:.1f} ms "
        f"({model_s:.1f} s), kfold5 cross-validation {cv_s / n_eps * 1e3:.1f} ms ({cv_s:.1f} s), "
        f"ratio {model_s / cv_s:.2f}"
    )
    return status


def main(
    recordings: Path | None, out: Path, only: tuple[str, ...] = PARTS, actions: tuple[str, ...] = ("place",)
) -> int:
    status = 0
    with tempfile.TemporaryDirectory() as tmp:
        root = recordings or synthetic_study(Path(tmp) / "study")
        if "whole" in only:
            status |= whole(root, out)[0]
        if "saved" in only:
            status |= saved(root, out / "saved")
        if "naive" in only:
            naive, fast = naive_vs_fast(root)
            print(
                f"place SVM per (episode, shift): naive {naive * 1e3:.2f} ms, fast {fast * 1e3:.3f} ms, "
                f"speed-up {naive / fast:.0f}x"
            )
        if "reading" in only:
            ours, library = reading(root)
            print(
                f"read one recording (gaze, state, events; median): ours {ours:.3f} s, mcap library "
                f"{library:.3f} s ({library / ours:.1f}x)"
            )
        if "breakdown" in only:
            for action in actions:
                fold_breakdown(root, action)
    return status


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recordings", nargs="?", type=Path)
    parser.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "bench_evaluate")
    parser.add_argument("--only", nargs="+", choices=PARTS, default=list(PARTS), help="parts to run")
    parser.add_argument(
        "--action", nargs="+", choices=("pick", "place"), default=["place"], help="the breakdown's actions"
    )
    args = parser.parse_args()
    sys.exit(main(args.recordings, args.out, tuple(args.only), tuple(args.action)))
