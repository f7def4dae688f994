"""The joint model's compiled live call gives the fitted pipeline's probabilities.

Each model is fitted on random episodes (so its weights are arbitrary, which is what an equality
needs), then both calls score random contexts: windows with gaps (leading, trailing, whole), ties
(objects with the same window), objects without a window, a pick's padded partners, episodes
without a choosable candidate, tasks with and without an order of steps.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.pipeline import Pipeline

from predictor.candidates import PickContext, PlaceContext
from predictor.live_joint import LiveJoint
from predictor.models import FeatureParams, fit, make_model
from predictor.online import OnlineScorer
from predictor.persist import load_models

KW = {"window_s": 1.0, "rate_hz": 20.0}  # 20 samples: windows short enough to be on an object
W = 20


def windows(rng: np.random.Generator, ids: list[str]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for o in ids:
        kind = rng.integers(6)
        if kind == 0:
            continue  # no window: the object is absent
        d = rng.uniform(0, 200, W)
        if kind == 1:
            d[: rng.integers(1, W)] = np.nan  # a leading gap
        elif kind == 2:
            d[rng.random(W) < 0.3] = np.nan
        elif kind == 3:
            d[:] = np.nan
        elif kind == 4 and out:
            d = out[next(iter(out))].copy()  # a tie with another object
        out[o] = d
    return out


def place_context(rng: np.random.Generator, ordered: bool) -> PlaceContext:
    n = int(rng.integers(1, 25))
    cells = tuple(f"cell/{i}" for i in range(n))
    matches = tuple(bool(rng.random() < 0.3) for _ in range(n))
    complete = tuple(bool(rng.random() < 0.3) for _ in range(n))
    ranks = tuple(int(r) for r in rng.integers(-1, 5, n)) if ordered else ()
    ranks2 = tuple(int(r) for r in rng.integers(-1, 5, n)) if ordered else ()
    return PlaceContext(cells, matches, complete, ranks, ranks2)


def pick_context(rng: np.random.Generator, ordered: bool) -> PickContext:
    n = int(rng.integers(1, 5))
    stock = tuple(f"stock/{i}" for i in range(n))
    partners = tuple(
        tuple(f"cell/{j}" for j in rng.choice(8, int(rng.integers(0, 4)), replace=False)) for _ in range(n)
    )
    ranks = tuple(int(r) for r in rng.integers(-1, 5, n)) if ordered else ()
    ranks2 = tuple(int(r) for r in rng.integers(-1, 5, n)) if ordered else ()
    return PickContext(stock, partners, ranks, ranks2)


def context(rng: np.random.Generator, action: str, ordered: bool) -> PickContext | PlaceContext:
    return pick_context(rng, ordered) if action == "pick" else place_context(rng, ordered)


def ids_of(c: PickContext | PlaceContext) -> list[str]:
    extra = [o for p in c.partners for o in p] if isinstance(c, PickContext) else []
    return list(dict.fromkeys([*c.candidates, *extra]))


def fitted_scorer(action: str, gap_fill: str, seed: int) -> OnlineScorer:
    """A joint model fitted on 80 random episodes with a random chosen candidate each."""
    rng = np.random.default_rng(seed)
    params = FeatureParams(sigma_mm=60.0, gap_fill=gap_fill, **KW)
    plain = OnlineScorer(action, params, None, None, "joint")  # type: ignore[arg-type]
    rows, y, g = [], [], []
    for e in range(80):
        c = context(rng, action, ordered=e % 2 == 0)
        X = plain.rows(c, windows(rng, ids_of(c)))
        chosen = int(rng.integers(len(X)))
        rows.append(X)
        y += [int(i == chosen) for i in range(len(X))]
        g += [e] * len(X)
    width = max(X.shape[1] for X in rows)
    if action == "pick":  # pad every row to the most partners (as build_rows does)
        rows = [_pad_pick(X, width) for X in rows]
    pipe = fit(make_model("joint", action, params), np.vstack(rows), np.asarray(y), np.asarray(g))
    return OnlineScorer(action, params, pipe, None, "joint", LiveJoint.of(pipe))


def _pad_pick(X: np.ndarray, width: int) -> np.ndarray:
    k = width - X.shape[1]
    return np.hstack([X[:, : X.shape[1] - 3], np.full((len(X), k), np.nan), X[:, -3:]])


@pytest.mark.parametrize("gap_fill", ["hold", "zero"])
@pytest.mark.parametrize("action", ["pick", "place"])
def test_the_compiled_call_gives_the_pipelines_probabilities(action: str, gap_fill: str) -> None:
    compiled = fitted_scorer(action, gap_fill, seed=1)
    assert compiled.compiled is not None
    pipeline = dataclasses.replace(compiled, compiled=None)
    rng = np.random.default_rng(2)
    worst, same_choice, n = 0.0, 0, 0
    for e in range(300):
        c = context(rng, action, ordered=e % 3 != 0)
        w = windows(rng, ids_of(c))
        got, want = compiled.probabilities(c, w), pipeline.probabilities(c, w)
        assert list(got) == list(want)
        a, b = np.array(list(got.values())), np.array(list(want.values()))
        assert np.isclose(a.sum(), 1.0)
        worst = max(worst, float(np.abs(a - b).max()))
        top = np.sort(b)[-2:] if len(b) > 1 else b
        if len(b) == 1 or top[1] - top[0] > 1e-6:  # not a near-tie
            n += 1
            same_choice += int(np.argmax(a) == np.argmax(b))
    assert worst < 1e-5
    assert same_choice == n and n > 250


def test_the_trained_models_calls_agree(model_dir: Path) -> None:
    """The models ``blockcopy train`` saves (4 s at 75 Hz), on a pick and a full pattern's place."""
    models, params, _ = load_models(model_dir)
    rng = np.random.default_rng(3)
    cells = tuple(f"cell/{i}" for i in range(24))
    place = PlaceContext(cells, tuple(i % 4 == 0 for i in range(24)), tuple(i % 3 == 0 for i in range(24)))
    pick = PickContext(tuple(f"stock/{i}" for i in range(4)), tuple((f"cell/{i}",) for i in range(4)))
    for action, c in (("pick", pick), ("place", place)):
        scorer = OnlineScorer.from_models(models, params, action, "joint")
        assert scorer.compiled is not None
        pipeline = dataclasses.replace(scorer, compiled=None)
        for _ in range(20):
            w = {o: rng.uniform(0, 400, params.window) for o in (*cells, *pick.candidates)}
            for o in rng.choice(list(w), 5):
                w[o][rng.random(params.window) < 0.2] = np.nan
            a = np.array(list(scorer.probabilities(c, w).values()))
            b = np.array(list(pipeline.probabilities(c, w).values()))
            assert np.abs(a - b).max() < 1e-5


def test_only_what_it_computes_is_compiled() -> None:
    params = FeatureParams(sigma_mm=60.0, gap_fill="interpolate", **KW)
    assert LiveJoint.of(make_model("joint", "place", params)) is None  # not fitted
    fitted = fitted_scorer("place", "hold", seed=4).pipeline
    interpolated = Pipeline(
        [("features", clone(fitted.steps[0][1]).set_params(gap_fill="interpolate")), fitted.steps[1]]
    )
    assert LiveJoint.of(interpolated) is None  # a gap fill it does not compute
    assert LiveJoint.of(make_model("svm", "place", params)) is None


def test_a_wrong_shape_is_refused_before_the_compiled_loop() -> None:
    compiled = fitted_scorer("pick", "hold", seed=5).compiled
    assert compiled is not None
    stack = np.full((3, W), np.nan)
    index = np.zeros((2, 2), dtype=np.int64)
    assert np.isclose(compiled.proba(stack, index, np.zeros((2, 3))).sum(), 1.0)
    with pytest.raises(ValueError, match="context"):
        compiled.proba(stack, index, np.zeros((2, 1)))  # the ranks missing
    with pytest.raises(ValueError, match="outside"):
        compiled.proba(stack, index + 3, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="windows of shape"):
        compiled.proba(np.full((3, W + 1), np.nan), index, np.zeros((2, 3)))


def test_every_call_takes_the_one_compiled_type(model_dir: Path) -> None:
    """Numba compiles once per argument type, for seconds: a call whose arrays differ from the
    warm-up's in writeability would compile in a live role (and a hang check could kill it)."""
    from predictor.live_joint import _proba, compile_now

    compile_now()
    models, params, _ = load_models(model_dir)
    cells = tuple(f"cell/{i}" for i in range(24))
    place = PlaceContext(cells, tuple(i % 4 == 0 for i in range(24)), tuple(i % 3 == 0 for i in range(24)))
    pick = PickContext(tuple(f"stock/{i}" for i in range(4)), tuple((f"cell/{i}",) for i in range(4)))
    w = {o: np.full(params.window, 50.0) for o in (*cells, *pick.candidates)}
    for action, c in (("pick", pick), ("place", place)):
        scorer = OnlineScorer.from_models(models, params, action, "joint")
        assert scorer.compiled is not None
        scorer.probabilities(c, w)  # the live layout's read-only arrays
        stack = np.full((3, params.window), np.nan)
        scorer.compiled.proba(
            stack, np.zeros((2, 1), dtype=np.int32), np.zeros((2, 3 if action == "pick" else 4))
        )
    assert len(_proba.signatures) == 1, _proba.signatures
