"""The joint model's live call, compiled: one episode's probabilities from its distance windows.

The live predictor scores one episode at each gaze sample (75 Hz): 4 stock pieces and their open
cells for a pick, 24 cells for a place. Through the fitted pipeline that call is some 150 small
numpy operations (the profiles, the summaries, the visits, the relative features twice, the
utility), and on a session's loaded cores each costs more than the arithmetic it does. Here the
same definitions run as one compiled loop over the episode (numba), from the same fitted
pipeline's parameters:

- the profile :func:`predictor.series.vap` after the gap fill (``hold`` or ``zero``), in float32;
- per object the summaries of :func:`predictor.summary.summarise` (the five weighted means, the
  newest sample, the share on the object, the time since) and :func:`predictor.joint.visits`;
- a pick's best partner (:func:`predictor.features.best_partner`: the most attention in the
  window), the task order's features, the context and the validity of
  :func:`predictor.joint.base_features`;
- the relative features of :func:`predictor.joint.relative_features` among all candidates and
  among the choosable ones, folded straight into the utility with the fitted weights; the softmax
  over the competing candidates.

It computes the means in float64 and rounds them to float32 where the pipeline takes a float32
matrix product, so a feature can differ from the pipeline's in its last float32 digit, and a
prediction only where two candidates are that close (``tests/unit/predictor/test_live_joint.py``
compares the two; the live/offline agreement test covers the role). A pipeline this does not
cover (another gap fill, or not a joint model) has no compiled call (:meth:`LiveJoint.of` gives
None) and the live predictor runs the pipeline itself.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar, cast

import numpy as np
from numba import njit
from numpy.typing import NDArray

from predictor.features import PickProfile, PlaceProfile
from predictor.joint import N_RELATIVE, JointLogit
from predictor.series import FloatArray
from predictor.summary import N_SUMMARY, _mean_weights

#: Features per object: the summaries (:data:`~predictor.summary.N_SUMMARY`) and the two of visits.
N_OBJECT = N_SUMMARY + 2
#: The task order's attention columns (step rank, type rank).
N_ORDER = 2
#: The gap fills compiled here (:data:`predictor.series.GAP_FILLERS`).
FILLS = {"zero": 0, "hold": 1}

log = logging.getLogger(__name__)
F = TypeVar("F", bound=Callable[..., Any])


def _compiled(fn: F) -> F:
    """``fn`` compiled, its machine code kept in numba's cache (``__pycache__`` beside this file,
    else the user's cache directory) so a later process loads it in a fraction of a second instead
    of compiling for seconds; without a writable cache, compiled in each process."""
    try:
        return cast(F, njit(cache=True, nogil=True)(fn))
    except RuntimeError as err:  # no cache locator: nowhere to write
        log.warning("numba cannot cache %s (%s): it compiles in each process", fn.__name__, err)
        return cast(F, njit(nogil=True)(fn))


@dataclass(frozen=True)
class LiveJoint:
    """A fitted joint pipeline's parameters, for :meth:`proba`."""

    pick: bool
    window: int
    rate_hz: float
    coef32: np.float32  # -1 / 2σ², as vap computes it
    fill: int
    means: NDArray[np.float32]  # (W, 5) the summaries' mean weights
    w_all: FloatArray  # (A, 5) weights of the relative features among all candidates
    w_valid: FloatArray  # (A, 5) among the choosable ones
    w_context: FloatArray  # (C,)
    offset: float  # mean_ @ w: the standardisation folded in
    valid_only: bool

    def __post_init__(self) -> None:
        # the parameters in the one type the compiled call takes (:func:`_frozen`), once here
        # rather than at every gaze sample
        for name, kind in (("pick", bool), ("window", int), ("rate_hz", float), ("fill", int)):
            object.__setattr__(self, name, kind(getattr(self, name)))
        object.__setattr__(self, "offset", float(self.offset))
        object.__setattr__(self, "valid_only", bool(self.valid_only))
        object.__setattr__(self, "coef32", np.float32(self.coef32))
        object.__setattr__(self, "means", _frozen(self.means, np.float32))
        for name in ("w_all", "w_valid", "w_context"):
            object.__setattr__(self, name, _frozen(getattr(self, name), np.float64))

    @classmethod
    def of(cls, pipeline: Any) -> LiveJoint | None:
        """From ``Pipeline([PickProfile(context=True) | PlaceProfile(order=True), JointLogit])``;
        None for any other pipeline or gap fill."""
        steps = getattr(pipeline, "steps", None)
        if not steps or len(steps) != 2:
            return None
        features, joint = steps[0][1], steps[1][1]
        if not isinstance(joint, JointLogit) or not hasattr(joint, "coef_"):
            return None
        pick = isinstance(features, PickProfile) and features.context
        if not (pick or (isinstance(features, PlaceProfile) and features.order)):
            return None
        if features.gap_fill not in FILLS or (joint.action == "pick") != pick:
            return None
        window = features.window
        if round(joint.window_s * joint.rate_hz) != window or joint.rate_hz != features.rate_hz:
            return None
        n_attention = (2 * N_OBJECT if pick else N_OBJECT) + N_ORDER
        w = np.asarray(joint.coef_ / joint.scale_, dtype=np.float64)
        n_rel = n_attention * N_RELATIVE
        if len(w) != 2 * n_rel + 2 + (not pick):
            return None
        sigma = np.float32(features.sigma_mm)
        return cls(
            pick=pick,
            window=window,
            rate_hz=float(features.rate_hz),
            coef32=np.float32(-0.5) / (sigma * sigma),
            fill=FILLS[features.gap_fill],
            means=_mean_weights(window, float(features.rate_hz), np.dtype(np.float32).str),
            w_all=w[:n_rel].reshape(n_attention, N_RELATIVE),
            w_valid=w[n_rel : 2 * n_rel].reshape(n_attention, N_RELATIVE),
            w_context=w[2 * n_rel :],
            offset=float(joint.mean_ @ w),
            valid_only=bool(joint.valid_only),
        )

    def proba(self, stack: FloatArray, index: NDArray[np.int64], extra: FloatArray) -> FloatArray:
        """P(chosen) per candidate row. ``stack`` (objects, W): distance windows (mm, NaN in
        gaps); ``index`` (rows, 1 + K): each row's objects in ``stack`` (the candidate, then a
        pick's partners; padding points at an all-NaN window); ``extra``: the rows' context
        columns (:func:`predictor.rows.row_layout`)."""
        # the compiled loop does not check its indices: a wrong shape must not get that far
        if stack.ndim != 2 or stack.shape[1] != self.window or len(stack) == 0:
            raise ValueError(f"windows of shape {stack.shape}, expected (objects, {self.window})")
        n_extra = 3 if self.pick else 4
        if extra.shape != (len(index), n_extra) or index.ndim != 2 or index.shape[1] < 1:
            raise ValueError(
                f"rows {index.shape} with context {extra.shape}: expected (n, 1 + K), (n, {n_extra})"
            )
        if index.size and (index.min() < 0 or index.max() >= len(stack)):
            raise ValueError(f"row index outside the {len(stack)} windows")
        return _proba(
            _frozen(stack, np.float64),
            _frozen(index, np.int64),
            _frozen(extra, np.float64),
            self.pick,
            self.coef32,
            self.fill,
            self.means,
            self.rate_hz,
            self.w_all,
            self.w_valid,
            self.w_context,
            self.offset,
            self.valid_only,
        )

    def warm_up(self) -> None:
        """Compile (or load the compiled code from numba's cache) now, not at the first sample."""
        k = 2 if self.pick else 1
        extra = np.zeros((2, 3 if self.pick else 4))
        self.proba(np.full((3, self.window), np.nan), np.zeros((2, k), dtype=np.int64), extra)


def _frozen(a: Any, dtype: type[np.generic]) -> Any:
    """``a`` as a read-only C-contiguous array of ``dtype`` (a view where it already is one). Numba
    compiles a function once per argument type, and an array's writeability is part of it: the
    live layout's arrays are read-only, a caller's may not be. Every call takes this one type, the
    one :func:`compile_now` puts in the cache, so that no call compiles (for seconds) in a role."""
    view = np.ascontiguousarray(a, dtype=dtype).view()
    view.flags.writeable = False
    return view


@_compiled
def _object_features(
    stack: FloatArray, coef32: np.float32, fill: int, means: NDArray[np.float32], rate_hz: float
) -> tuple[FloatArray, FloatArray]:
    """Per object: its :data:`N_OBJECT` features and its profile's sum (for the best partner)."""
    m, w = stack.shape
    feats = np.zeros((m, N_OBJECT))
    sums = np.zeros(m)
    p = np.empty(w, dtype=np.float32)
    for j in range(m):
        last = np.float32(np.nan)
        for t in range(w):
            x = np.float32(stack[j, t])
            if fill == 1:
                if np.isnan(x):
                    x = last
                else:
                    last = x
            v = np.float32(np.exp(np.float32(np.float32(x * x) * coef32)))
            p[t] = np.float32(0.0) if np.isnan(v) else v
        acc = np.zeros(5)
        total = 0.0
        on = 0
        last_on = -1
        entries = 0
        longest = 0
        run = 0
        for t in range(w):
            x64 = np.float64(p[t])
            total += x64
            for k in range(5):
                acc[k] += x64 * np.float64(means[t, k])
            if p[t] > 0.5:
                on += 1
                last_on = t
                if run == 0:
                    entries += 1
                run += 1
                if run > longest:
                    longest = run
            else:
                run = 0
        for k in range(5):
            feats[j, k] = np.float64(np.float32(acc[k]))
        feats[j, 5] = np.float64(p[w - 1])
        feats[j, 6] = on / w
        feats[j, 7] = (w - 1 - last_on) / rate_hz if last_on >= 0 else w / rate_hz
        feats[j, 8] = entries * rate_hz / w
        feats[j, 9] = longest / rate_hz
        sums[j] = total
    return feats, sums


@_compiled
def _add_relative(a: FloatArray, rows: NDArray[np.int64], weights: FloatArray, u: FloatArray) -> None:
    """Add to ``u`` each of ``rows``' relative features (share, leads, margin, rank, and the
    value itself, among ``rows``) times ``weights``."""
    ns = len(rows)
    n_cols = a.shape[1]
    for c in range(n_cols):
        total = 0.0
        first = -np.inf
        for r in rows:
            total += a[r, c]
            if a[r, c] > first:
                first = a[r, c]
        n_top = 0
        second = -np.inf
        for r in rows:
            if a[r, c] == first:
                n_top += 1
            elif a[r, c] > second:
                second = a[r, c]
        if n_top > 1:
            second = first
        for r in rows:
            x = a[r, c]
            share = x / total if total > 0 else 1.0 / ns
            leads = 1.0 if x >= first else 0.0
            if ns > 1:
                best_other = second if (leads > 0 and n_top == 1) else first
                margin = x - best_other
                below = 0
                ties = 0
                for q in rows:
                    if x > a[q, c]:
                        below += 1
                    elif x == a[q, c]:
                        ties += 1
                rank = (below + 0.5 * (ties - 1)) / (ns - 1)
            else:
                margin = 0.0
                rank = 0.5
            u[r] += (
                x * weights[c, 0]
                + share * weights[c, 1]
                + leads * weights[c, 2]
                + margin * weights[c, 3]
                + rank * weights[c, 4]
            )


@_compiled
def _proba(
    stack: FloatArray,
    index: NDArray[np.int64],
    extra: FloatArray,
    pick: bool,
    coef32: np.float32,
    fill: int,
    means: NDArray[np.float32],
    rate_hz: float,
    w_all: FloatArray,
    w_valid: FloatArray,
    w_context: FloatArray,
    offset: float,
    valid_only: bool,
) -> FloatArray:
    n = index.shape[0]
    feats, sums = _object_features(stack, coef32, fill, means, rate_hz)
    n_attention = w_all.shape[0]
    a = np.zeros((n, n_attention))
    valid = np.zeros(n, dtype=np.bool_)
    u = np.zeros(n)
    gap = stack.shape[0] - 1  # an all-NaN window: a zero profile, as best_partner's zeros
    for i in range(n):
        a[i, :N_OBJECT] = feats[index[i, 0]]
        if pick:
            best = gap
            best_sum = -np.inf
            for k in range(1, index.shape[1]):
                if sums[index[i, k]] > best_sum:  # the first of equals, as argmax
                    best_sum = sums[index[i, k]]
                    best = index[i, k]
            a[i, N_OBJECT : 2 * N_OBJECT] = feats[best]
            n_partners = extra[i, 0]
            ranks = extra[i, 1:3]
            valid[i] = n_partners > 0
            u[i] += np.log1p(n_partners) * w_context[0] + (1.0 if n_partners > 0 else 0.0) * w_context[1]
        else:
            matches, complete = extra[i, 0], extra[i, 1]
            ranks = extra[i, 2:4]
            valid[i] = matches > 0 and complete == 0
            u[i] += (
                matches * w_context[0] + complete * w_context[1] + (1.0 if valid[i] else 0.0) * w_context[2]
            )
        for k in range(N_ORDER):
            r = ranks[k]
            a[i, n_attention - N_ORDER + k] = 1.0 / (1.0 + max(r, 0.0)) if r >= 0 else 0.0
    _add_relative(a, np.arange(n), w_all, u)
    chosen = np.flatnonzero(valid)
    if len(chosen):
        _add_relative(a, chosen, w_valid, u)
    competing = valid if (valid_only and len(chosen)) else np.ones(n, dtype=np.bool_)
    top = -np.inf
    for i in range(n):
        u[i] -= offset
        if competing[i] and u[i] > top:
            top = u[i]
    p = np.zeros(n)
    total = 0.0
    for i in range(n):
        if competing[i]:
            p[i] = np.exp(u[i] - top)
            total += p[i]
    for i in range(n):
        p[i] /= total
    return p


def compile_now() -> None:
    """Compile the call for both actions (or load it from the cache): ``python -m
    predictor.live_joint``, which ``make`` runs before a session or the tests, so that no role
    compiles while a session starts."""
    w = 4
    means = np.full((w, 5), 0.25, dtype=np.float32)
    for pick in (True, False):
        n_attention = (2 * N_OBJECT if pick else N_OBJECT) + N_ORDER
        rel = np.zeros((n_attention, N_RELATIVE))
        LiveJoint(pick, w, 1.0, np.float32(-1e-4), 1, means, rel, rel, np.zeros(3), 0.0, True).warm_up()


if __name__ == "__main__":
    compile_now()
