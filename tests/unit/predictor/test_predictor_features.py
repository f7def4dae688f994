"""Features on hand-made gaze: a fixation on an object is full attention on that object."""

from __future__ import annotations

import numpy as np
import pytest

from predictor.features import PickProfile, PlaceProfile
from predictor.features import PlaceProfile as _PlaceProfile
from predictor.series import fill_hold, fill_interpolate, grid_ns, resample, vap
from predictor.summary import ProfileSummary, summarise

W = 300


def test_fixation_on_object_k_gives_profile_one_at_k() -> None:
    objects = np.array([[100.0, 100.0], [300.0, 100.0], [500.0, 400.0]])
    gaze = np.tile(objects[1], (W, 1))  # a 4 s fixation on object 1
    d = np.linalg.norm(gaze[None, :, :] - objects[:, None, :], axis=2)  # (objects, W)
    rows = np.hstack([d, np.zeros((3, 2)), np.full((3, 2), -1.0)])  # matches, complete, no order
    p = PlaceProfile().fit(rows).transform(rows)[:, :W]
    np.testing.assert_allclose(p[1], 1.0)
    assert p[0].max() < 0.01 and p[2].max() < 1e-6
    # sigma: at 60 mm the profile is exp(-1/2)
    assert vap(np.array([60.0]), 60.0)[0] == pytest.approx(np.exp(-0.5))


def test_gaps_are_zero_attention_or_filled() -> None:
    d = np.array([[0.0, np.nan, np.nan, 120.0, np.nan]])
    np.testing.assert_allclose(vap(d, 60.0), [[1.0, 0, 0, np.exp(-2), 0]])
    np.testing.assert_allclose(fill_hold(d), [[0.0, 0.0, 0.0, 120.0, 120.0]])
    np.testing.assert_allclose(fill_interpolate(d), [[0.0, 40.0, 80.0, 120.0, 120.0]])
    lead = np.array([[np.nan, 5.0]])
    assert np.isnan(fill_hold(lead)[0, 0]) and np.isnan(fill_interpolate(lead)[0, 0])


@pytest.mark.parametrize("shape", [(7,), (5, 40), (3, 4, 40), (0, 40), (3, 0)])
def test_fill_hold_is_its_definition(shape: tuple[int, ...]) -> None:
    """Each sample holds the newest valid value at or before it along the last axis (NaN before the
    first), for any number of leading axes, float32 and float64 alike."""
    rng = np.random.default_rng(2)
    for dtype in (np.float32, np.float64):
        d = rng.uniform(0, 400, shape).astype(dtype)
        d[rng.random(shape) < 0.3] = np.nan
        expected = d.copy()
        for row in expected.reshape(-1, shape[-1]) if d.size else ():
            for k in range(1, len(row)):
                if np.isnan(row[k]):
                    row[k] = row[k - 1]
        got = fill_hold(d)
        assert got.dtype == d.dtype and got.shape == d.shape
        np.testing.assert_array_equal(got, expected)


def test_pick_profile_takes_the_most_attended_partner() -> None:
    own = np.full(W, 0.0)
    far = np.full(W, 500.0)
    near_late = np.r_[np.full(W - 50, 500.0), np.zeros(50)]
    near_long = np.r_[np.zeros(200), np.full(W - 200, 500.0)]
    row = np.concatenate([own, near_late, near_long, far, [3.0, -1.0, -1.0]])[None, :]
    out = PickProfile().fit(row).transform(row)
    assert out.shape == (1, 2 * W)
    np.testing.assert_allclose(out[0, W:], vap(near_long, 60.0), rtol=1e-5, atol=1e-7)
    no_partner = np.concatenate([own, np.full(3 * W, np.nan), [0.0, -1.0, -1.0]])[None, :]
    np.testing.assert_allclose(PickProfile().fit(no_partner).transform(no_partner)[0, W:], 0.0)


def test_window_parameters_are_the_transformers() -> None:
    t = PlaceProfile(sigma_mm=16.0, window_s=2.0, rate_hz=60.0)
    rows = np.zeros((2, 120 + 4))
    assert t.fit(rows).transform(rows).shape == (2, 122)
    assert PlaceProfile(window_s=2.0, rate_hz=60.0, order=True).fit(rows).transform(rows).shape == (2, 124)
    with pytest.raises(ValueError, match="expected 120"):
        PlaceProfile(window_s=2.0, rate_hz=60.0).fit(rows[:, :10]).transform(rows[:, :10])
    with pytest.raises(ValueError, match="gap_fill"):
        PlaceProfile(gap_fill="guess").fit(rows)


def test_summary_recency_sees_the_last_fixation() -> None:
    early = np.r_[np.zeros(100), np.full(W - 100, 500.0), [1.0, 0.0, -1.0, -1.0]]
    late = np.r_[np.full(W - 100, 500.0), np.zeros(100), [1.0, 0.0, -1.0, -1.0]]
    profiles = _PlaceProfile().fit(np.vstack([early, late])).transform(np.vstack([early, late]))
    f = ProfileSummary(action="place").fit(profiles).transform(profiles)
    assert f[0, 0] == pytest.approx(f[1, 0], abs=1e-6)  # same dwell
    assert f[1, 3] > 10 * f[0, 3]  # recency-weighted attention prefers the late fixation


def test_resample_75hz_keeps_samples_and_gaps() -> None:
    t = np.arange(20, dtype=np.int64) * 13_333_333 + 5_000_000
    xy = np.column_stack([np.arange(20.0), np.zeros(20)])
    xy[7:10] = np.nan
    grid = grid_ns(int(t[0]), int(t[-1]), 75.0)
    out = resample(t, xy, grid)
    assert len(out) == 20
    np.testing.assert_allclose(out[:7, 0], np.arange(7.0), atol=1e-3)
    assert np.isnan(out[7:10]).all()
    # 150 Hz input onto a 75 Hz grid: interpolated between neighbours
    t2 = np.arange(40, dtype=np.int64) * 6_666_667
    out2 = resample(t2, np.column_stack([t2 / 1e6, t2 * 0.0]), grid_ns(0, int(t2[-1]), 75.0))
    np.testing.assert_allclose(out2[:, 0], grid_ns(0, int(t2[-1]), 75.0) / 1e6, atol=1e-3)


def test_summary_features_by_hand() -> None:
    """On for the last 0.4 s (30 samples), off before: every summary column by hand."""
    p = np.zeros((3, W), dtype=np.float32)
    p[0, -30:] = 1.0
    p[2, W - 1 - 75] = 0.9  # one sample on, 1 s before the window's end
    s = summarise(p, 75.0)
    age = np.arange(W)[::-1] / 75.0  # age of each sample, newest last

    def weighted(tau: float) -> float:
        k = np.exp(-age / tau)
        return float(k[-30:].sum() / k.sum())

    expected = [30 / W, 30 / 38, 30 / 75, weighted(0.25), weighted(1.0), 1.0, 30 / W, 0.0]
    np.testing.assert_allclose(s[0], expected, rtol=1e-6)
    np.testing.assert_allclose(s[1], [0, 0, 0, 0, 0, 0, 0, W / 75.0])  # never on: 4 s since
    assert s[2, 7] == pytest.approx(1.0) and s[2, 6] == pytest.approx(1 / W)
