"""The joint model: scikit-learn's estimator contract, invariance to candidate order, that it learns
what comparing candidates carries, and a skops round trip through the model files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray
from sklearn.base import clone

from predictor.joint import Groups, JointLogit, relative_features, visits
from predictor.models import FeatureParams, fit, is_joint, make_model, scores
from predictor.persist import load_models, save_models
from predictor.scoring import EpisodeGrid

W = 20  # window_s 1 s at 20 Hz
KW = {"window_s": 1.0, "rate_hz": 20.0}


def place_episodes(
    n_eps: int, seed: int, decoy: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]]:
    """Place profile rows ``[VAP (W), matches, complete, step_rank, type_rank]`` of a task without
    an order of steps (ranks -1): 3-6 candidates per episode, the chosen one a matching open cell
    looked at for a while. With ``decoy`` a complete cell draws the most attention in every episode
    (what dwell would pick)."""
    rng = np.random.default_rng(seed)
    X, y, g = [], [], []
    for e in range(n_eps):
        k = int(rng.integers(3, 7))
        chosen = int(rng.integers(k))
        for i in range(k):
            level = 0.8 if i == chosen else rng.uniform(0.0, 0.6)
            p = np.clip(level + rng.normal(0, 0.15, W), 0, 1)
            matches, complete = (1.0, 0.0) if i == chosen else (float(rng.integers(2)), 0.0)
            if decoy and i == (chosen + 1) % k:
                p, matches, complete = np.clip(p * 0 + 0.95, 0, 1), 1.0, 1.0
            X.append(np.r_[p, matches, complete, -1.0, -1.0])
            y.append(int(i == chosen))
            g.append(e)
    return np.asarray(X), np.asarray(y), np.asarray(g)


def episode_accuracy(p: NDArray[np.float64], y: NDArray[np.int64], g: NDArray[np.int64]) -> float:
    return float(EpisodeGrid.of(g, y).correct(p).mean())


def test_follows_the_estimator_contract() -> None:
    X, y, g = place_episodes(60, seed=0)
    model = JointLogit(action="place", **KW)
    assert clone(model).get_params() == model.get_params()
    fitted = model.fit(X, y, groups=g)
    assert fitted is model and list(model.classes_) == [0, 1] and model.n_features_in_ == W + 4
    p = model.predict_proba(X, groups=g)
    assert p.shape == (len(X), 2) and np.allclose(p.sum(axis=1), 1.0)
    per_episode = np.bincount(g, weights=p[:, 1])
    assert np.allclose(per_episode, 1.0), "an episode's probabilities sum to one"
    assert model.predict(X, groups=g).sum() >= g.max() + 1
    again = clone(model).fit(X, y, groups=g)
    assert np.array_equal(again.predict_proba(X, groups=g), p), "fitting is deterministic"
    with pytest.raises(ValueError, match="groups of shape"):
        model.predict_proba(X, groups=g[:-1])


def test_invariant_to_candidate_order() -> None:
    X, y, g = place_episodes(80, seed=1)
    model = JointLogit(action="place", **KW).fit(X, y, groups=g)
    p = model.predict_proba(X, groups=g)[:, 1]
    rng = np.random.default_rng(7)
    perm = rng.permutation(len(X))  # candidates shuffled within and across episodes
    p_perm = model.predict_proba(X[perm], groups=g[perm] + 1000)[:, 1]
    assert np.allclose(p_perm, p[perm], rtol=0, atol=1e-10)
    refit = JointLogit(action="place", **KW).fit(X[perm], y[perm], groups=g[perm])
    assert np.allclose(refit.predict_proba(X, groups=g)[:, 1], p, atol=1e-4), "the fit does not see order"


def test_relative_features_compare_within_the_episode() -> None:
    a = np.array([[1.0], [3.0], [3.0], [0.0], [5.0]])
    groups = Groups(np.array([0, 0, 0, 1, 1]), 5)
    _, share, leads, margin, rank = relative_features(a, groups).T
    assert np.allclose(share, [1 / 7, 3 / 7, 3 / 7, 0, 1])
    assert list(leads) == [0, 1, 1, 0, 1]
    assert np.allclose(margin, [-2, 0, 0, -5, 5])
    assert np.allclose(rank, [0, 0.75, 0.75, 0, 1])
    alone = relative_features(np.array([[2.0]]), Groups(None, 1))
    assert np.allclose(alone, [[2.0, 1.0, 1.0, 0.0, 0.5]])


def test_learns_what_dwell_misses() -> None:
    """A complete cell that draws the most attention cannot be chosen: dwell picks it every time,
    the joint model learns to pass it over."""
    X, y, g = place_episodes(150, seed=2, decoy=True)
    Xt, yt, gt = place_episodes(100, seed=3, decoy=True)
    dwell = make_model("dwell", "place", FeatureParams(**KW)).fit(Xt, yt)
    model = JointLogit(action="place", **KW).fit(X, y, groups=g)
    ours = episode_accuracy(model.predict_proba(Xt, groups=gt)[:, 1], yt, gt)
    assert episode_accuracy(scores(dwell, Xt), yt, gt) == 0.0
    assert ours > 0.8, ours


def test_learns_the_order_of_steps() -> None:
    """Attention says nothing; the task's order does: the chosen cell is where the next step of
    the held block's type goes (type rank 0) in 9 episodes of 10. The ranks are shuffled among the
    candidates otherwise."""
    rng = np.random.default_rng(5)

    def episodes(n_eps: int) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]]:
        X, y, g = [], [], []
        for e in range(n_eps):
            k = int(rng.integers(3, 7))
            chosen = int(rng.integers(k))
            ranks = rng.permutation(k).astype(float)
            if rng.random() < 0.9:
                first = int(np.flatnonzero(ranks == 0)[0])
                ranks[[first, chosen]] = ranks[[chosen, first]]
            for i in range(k):
                p = np.clip(rng.uniform(0.0, 0.8) + rng.normal(0, 0.15, W), 0, 1)
                X.append(np.r_[p, 1.0, 0.0, ranks[i] + 2, ranks[i]])
                y.append(int(i == chosen))
                g.append(e)
        return np.asarray(X), np.asarray(y), np.asarray(g)

    X, y, g = episodes(200)
    Xt, yt, gt = episodes(200)
    model = JointLogit(action="place", **KW).fit(X, y, groups=g)
    ours = episode_accuracy(model.predict_proba(Xt, groups=gt)[:, 1], yt, gt)
    assert ours > 0.85, ours
    no_order = Xt.copy()
    no_order[:, -2:] = -1.0  # the same rows without an order: the model falls back to attention
    blind = episode_accuracy(model.predict_proba(no_order, groups=gt)[:, 1], yt, gt)
    assert blind < 0.5, blind
    next_step = make_model("next_step", "place", FeatureParams(**KW)).fit(Xt, yt)
    assert episode_accuracy(scores(next_step, Xt), yt, gt) == pytest.approx(ours, abs=0.05)


def test_pipeline_fits_with_episodes_and_round_trips_through_skops(tmp_path: Path) -> None:
    X, y, g = place_episodes(60, seed=4)
    params = FeatureParams(sigma_mm=60.0, gap_fill="hold", **KW)
    # the pipeline takes distance rows: turn the profiles back into distances
    d = np.sqrt(-2 * 60.0**2 * np.log(np.clip(X[:, :W], 1e-9, 1)))
    rows = np.hstack([d, X[:, W:]])
    model = make_model("joint", "place", params)
    assert is_joint(model)
    fit(model, rows, y, g)
    before = scores(model, rows, g)
    assert np.allclose(np.bincount(g, weights=before), 1.0)
    one = scores(model, rows[g == 0])  # no groups: one episode, as the live predictor scores
    assert np.allclose(one, before[g == 0])
    # a pick row: the piece's distances, one matching cell's, the number of open matching cells
    # and the ranks of a task without an order
    pick_rows = np.hstack([d, d[::-1], X[:, W : W + 1] * 2, X[:, W + 2 :]])
    pick = fit(make_model("joint", "pick", params), pick_rows, y, g)
    pick_before = scores(pick, pick_rows, g)
    save_models(tmp_path, {"pick": {"joint": pick}, "place": {"joint": model}}, params, {})
    loaded, _, _ = load_models(tmp_path)
    assert np.array_equal(scores(loaded["place"]["joint"], rows, g), before)
    assert np.array_equal(scores(loaded["pick"]["joint"], pick_rows, g), pick_before)


def brute_relative(a: NDArray[np.float64], g: NDArray[np.int64]) -> NDArray[np.float64]:
    """relative_features by its definition, one row and column at a time."""
    out = np.zeros((len(a), a.shape[1], 5))
    for i in range(len(a)):
        mates = np.flatnonzero(g == g[i])
        for c in range(a.shape[1]):
            x, col = a[i, c], a[mates, c]
            others = a[mates[mates != i], c]
            total = col.sum()
            share = x / total if total > 0 else 1.0 / len(mates)
            margin = x - others.max() if len(others) else 0.0
            rank = ((others < x).sum() + 0.5 * (others == x).sum()) / len(others) if len(others) else 0.5
            out[i, c] = [x, share, float(x >= col.max()), margin, rank]
    return out.reshape(len(a), -1)


def brute_visits(p: NDArray[np.float64], rate_hz: float) -> NDArray[np.float64]:
    """visits by its definition: walk each row."""
    out = np.zeros((len(p), 2))
    for i, row in enumerate(p):
        entries, run, longest, was_on = 0, 0, 0, False
        for v in row:
            on = v > 0.5
            entries += on and not was_on
            run = run + 1 if on else 0
            longest = max(longest, run)
            was_on = on
        out[i] = [entries * rate_hz / len(row), longest / rate_hz]
    return out


def test_relative_features_and_visits_match_their_definitions() -> None:
    """With many ties (values from a few levels) and episodes of 1 to 24 candidates."""
    rng = np.random.default_rng(11)
    sizes = [1, 2, 3, 24, 7, 24, 1, 5]
    g = np.repeat(np.arange(len(sizes)), sizes)
    a = rng.choice([0.0, 0.25, 0.5, 1.0, 2.0], size=(len(g), 4))
    perm = rng.permutation(len(g))  # rows of an episode need not be adjacent
    got = relative_features(a[perm], Groups(g[perm], len(g)))
    assert np.allclose(got, brute_relative(a[perm], g[perm]), rtol=0, atol=1e-12)
    for k in range(len(sizes)):  # one episode alone, as the live predictor scores (pairwise path)
        one = a[g == k]
        expected = brute_relative(one, np.zeros(len(one), dtype=np.int64))
        assert np.allclose(relative_features(one, Groups(None, len(one))), expected, rtol=0, atol=1e-12)
    p = rng.choice([0.0, 0.4, 0.6, 1.0], size=(50, 31), p=[0.3, 0.2, 0.2, 0.3])
    p[0], p[1], p[2, ::2] = 0.0, 1.0, 0.0  # never on, always on, alternating
    assert np.allclose(visits(p, 75.0), brute_visits(p, 75.0), rtol=0, atol=1e-12)
    assert visits(np.zeros((0, 5)), 75.0).shape == (0, 2)
