"""The models and baselines that rank an episode's candidates, registered by name.

Every model scores candidate rows (higher = more likely chosen); an episode's prediction is its
best-scoring candidate. Learned models are scikit-learn Pipelines ``(features, classifier)``;
baselines are estimators too, so the evaluation treats all of them alike.

- ``svm``: the paper's. RBF SVC on the VAP features, probabilities calibrated by Platt scaling
  (``CalibratedClassifierCV``, sigmoid, 3 folds, one SVC refitted on all data: ``ensemble=False``);
  cross-validated evaluation uses :func:`fit_model`'s single held-out split (one SVC fit per fold).
- ``boost``: ours. Histogram gradient boosting on summary features of the same profiles
  (:mod:`predictor.summary`): recency-weighted and recent attention, newest sample, time on and
  since the object, and the same for the best matching cell before a pick.
- ``joint``: ours. A conditional logit that scores an episode's candidates together
  (:mod:`predictor.joint`): candidate-relative attention features (share, lead, margin, rank),
  visits, the best matching cell's attention, the task's context; a softmax over the episode.
- ``nearest``: the candidate nearest to the gaze at the newest valid sample of the window.
- ``dwell``: the candidate with the most accumulated attention (sum of its VAP) in the window.
- ``nearest_valid``, ``dwell_valid``: the same, with the context the SVM gets: only candidates that
  can be chosen (a stock piece with an open matching cell; an open cell of the held piece's type)
  compete, unless none can; a valid candidate the gaze never reached still beats an invalid one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.calibration import CalibratedClassifierCV
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.model_selection import StratifiedGroupKFold
from sklearn.pipeline import Pipeline
from sklearn.svm import SVC
from threadpoolctl import threadpool_limits

from predictor.dataset import Action
from predictor.errors import EvaluationError
from predictor.features import PICK_EXTRA, PLACE_EXTRA, PickProfile, PlaceProfile, split_pick, split_place
from predictor.joint import JointLogit
from predictor.series import FloatArray, fill_hold, vap
from predictor.summary import ProfileSummary

LEARNED = ("svm", "boost", "joint")
BASELINES = ("nearest", "dwell", "nearest_valid", "dwell_valid", "next_step")
MODELS = (*LEARNED, *BASELINES)


@dataclass(frozen=True)
class FeatureParams:
    """Feature parameters shared by every model (the paper's defaults)."""

    sigma_mm: float = 60.0
    window_s: float = 4.0
    rate_hz: float = 75.0
    gap_fill: str = "hold"

    @property
    def window(self) -> int:
        return round(self.window_s * self.rate_hz)

    def as_kwargs(self) -> dict[str, Any]:
        return {
            "sigma_mm": self.sigma_mm,
            "window_s": self.window_s,
            "rate_hz": self.rate_hz,
            "gap_fill": self.gap_fill,
        }


#: A valid candidate that has no score of its own (no valid gaze sample in the window) still ranks
#: above every invalid one: ``valid_only`` baselines score it this, and invalid candidates -inf.
UNSEEN_VALID = -1e12


def valid_candidates(X: FloatArray, action: str) -> NDArray[np.bool_]:
    """Rows of candidates that can be chosen, from their context columns (:attr:`RowSet.valid`)."""
    if action == "pick":
        return np.asarray(X[:, -PICK_EXTRA] > 0)
    ctx = X[:, -PLACE_EXTRA:]
    return np.asarray((ctx[:, 0] > 0) & (ctx[:, 1] == 0))


def restrict(score: FloatArray, valid: NDArray[np.bool_]) -> FloatArray:
    """``score`` where ``valid`` (-inf there becoming :data:`UNSEEN_VALID`), -inf elsewhere."""
    return np.where(valid, np.where(np.isfinite(score), score, UNSEEN_VALID), -np.inf)


class _Baseline(ClassifierMixin, BaseEstimator):
    """Shared parameters of the baselines; ``fit`` learns nothing but the classes. ``valid_only``:
    only candidates that can be chosen compete (:func:`valid_candidates`)."""

    def __init__(
        self,
        action: str = "place",
        sigma_mm: float = 60.0,
        window_s: float = 4.0,
        rate_hz: float = 75.0,
        valid_only: bool = False,
    ) -> None:
        self.action = action
        self.sigma_mm = sigma_mm
        self.window_s = window_s
        self.rate_hz = rate_hz
        self.valid_only = valid_only

    def fit(self, X: Any, y: Any) -> _Baseline:
        self.classes_ = np.unique(np.asarray(y))
        return self

    def own(self, X: Any) -> FloatArray:
        X = np.asarray(X, dtype=np.float32)
        w = round(self.window_s * self.rate_hz)
        return split_pick(X, w)[0] if self.action == "pick" else split_place(X, w)[0]

    def decision_function(self, X: Any) -> FloatArray:
        score = self.score_own(self.own(X))
        return restrict(score, valid_candidates(np.asarray(X), self.action)) if self.valid_only else score

    def score_own(self, own: FloatArray) -> FloatArray:
        raise NotImplementedError

    def predict(self, X: Any) -> Any:
        return self.decision_function(X) > 0


class NearestGaze(_Baseline):
    """Score = minus the distance at the newest valid sample (-inf without any)."""

    def score_own(self, own: FloatArray) -> FloatArray:
        last = fill_hold(own)[:, -1]
        return np.where(np.isnan(last), -np.inf, -last)


class Dwell(_Baseline):
    """Score = accumulated attention, the sum of the VAP over the window (gaps count zero)."""

    def score_own(self, own: FloatArray) -> FloatArray:
        return vap(own, self.sigma_mm).sum(axis=1)


class NextStep(_Baseline):
    """No gaze: the task's order of steps alone. Score = minus the candidate's step rank (a pick:
    the block the next open step names; a place: the destination of the next open step of the held
    block's type), among the candidates that can be chosen. A task without an order (rank -1
    everywhere) ties every candidate: chance."""

    def decision_function(self, X: Any) -> FloatArray:
        X = np.asarray(X)
        return restrict(
            self.static(X[:, -PICK_EXTRA:] if self.action == "pick" else X[:, -PLACE_EXTRA:]),
            valid_candidates(X, self.action),
        )

    def static(self, extra: FloatArray) -> FloatArray:
        """The score from a row's context columns (:mod:`predictor.features`)."""
        rank = extra[:, 1] if self.action == "pick" else extra[:, 3]
        return np.where(rank >= 0, -rank, 0.0).astype(np.float64)


def single_openmp() -> threadpool_limits:
    """Histogram gradient boosting parallelises with OpenMP; on the small arrays of one fold or one
    batch of windows, on a shared 2-core machine, its threads cost up to ~100x more than they
    bring. Entered at each call (not once) because it limits only the runtimes loaded by then.
    BLAS keeps its threads: the SVM's matrix products use them well."""
    return threadpool_limits(limits=1, user_api="openmp")


def make_model(name: str, action: Action, params: FeatureParams, random_state: int = 0) -> Any:
    """A fresh, unfitted model by name."""
    kw = params.as_kwargs()
    if name == "svm":
        features = PickProfile(**kw) if action == "pick" else PlaceProfile(**kw)
        svc = SVC(kernel="rbf", C=1.0, gamma="scale", cache_size=1000)
        clf = CalibratedClassifierCV(svc, method="sigmoid", cv=3, ensemble=False)
        return Pipeline([("features", features), ("svm", clf)])
    if name == "boost":
        features = PickProfile(**kw) if action == "pick" else PlaceProfile(**kw)
        summary = ProfileSummary(action=action, window_s=params.window_s, rate_hz=params.rate_hz)
        gb = HistGradientBoostingClassifier(
            max_iter=100,
            learning_rate=0.1,
            max_leaf_nodes=15,
            early_stopping=False,
            random_state=random_state,
        )
        return Pipeline([("features", features), ("summary", summary), ("boost", gb)])
    if name == "joint":
        features = PickProfile(**kw, context=True) if action == "pick" else PlaceProfile(**kw, order=True)
        joint = JointLogit(action=action, window_s=params.window_s, rate_hz=params.rate_hz)
        return Pipeline([("features", features), ("joint", joint)])
    base = {k: kw[k] for k in ("sigma_mm", "window_s", "rate_hz")}
    if name in ("nearest", "nearest_valid"):
        return NearestGaze(action=action, valid_only=name == "nearest_valid", **base)
    if name in ("dwell", "dwell_valid"):
        return Dwell(action=action, valid_only=name == "dwell_valid", **base)
    if name == "next_step":
        return NextStep(action=action, valid_only=True, **base)
    raise EvaluationError(f"unknown model {name!r}, expected one of {list(MODELS)}")


class CalibrationSVC(SVC):
    """The SVC of cross-validated evaluation (:func:`fit_model`): ``CalibratedClassifierCV`` fits the
    sigmoid on its decision values for the held-out calibration rows, and those come from float64
    matrix products (:func:`predictor.fast.svc_decision`, libsvm's values to ~1e-12) instead of
    libsvm's per-row loop, a quarter of the fit's time. Never saved: ``blockcopy train`` fits a
    plain :class:`~sklearn.svm.SVC` (:func:`make_model`)."""

    def decision_function(self, X: Any) -> FloatArray:
        from predictor.fast import svc_decision

        return svc_decision(self, np.asarray(X, dtype=np.float64))


#: Share of a training set's episodes held out to fit the SVM's sigmoid (see :func:`fit_model`).
CALIBRATION_SHARE = 0.2


def calibration_split(
    y: NDArray[np.int64], groups: NDArray[np.int64] | None, random_state: int = 0
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(fit rows, calibration rows): about ``1 - CALIBRATION_SHARE`` of the episodes for the SVC
    and the rest for its sigmoid, stratified by label and grouped by episode (``groups``), so an
    episode's candidates stay on one side. Without groups every row is its own group."""
    g = np.arange(len(y)) if groups is None else np.asarray(groups)
    folds = StratifiedGroupKFold(round(1 / CALIBRATION_SHARE), shuffle=True, random_state=random_state)
    fit_rows, cal_rows = next(folds.split(np.zeros(len(y)), y, g))
    return fit_rows.astype(np.int64), cal_rows.astype(np.int64)


def fit_model(
    name: str,
    action: Action,
    params: FeatureParams,
    X: FloatArray,
    y: NDArray[np.int64],
    groups: NDArray[np.int64] | None = None,
    random_state: int = 0,
) -> Any:
    """A model fitted for cross-validated evaluation. The SVM's Platt sigmoid is fitted on one
    held-out split (:func:`calibration_split`) instead of :func:`make_model`'s inner 3-fold CV: one
    SVC fit (on ~80 % of the training episodes) instead of four; the same sigmoid, on held-out
    decision values as libsvm's Platt scaling, computed by :class:`CalibrationSVC`."""
    model = make_model(name, action, params, random_state)
    if name == "svm":
        svc = CalibrationSVC(**model.get_params()["svm__estimator"].get_params())
        model.set_params(
            svm__cv=[calibration_split(y, groups, random_state)], svm__ensemble=True, svm__estimator=svc
        )
    return fit(model, X, y, groups)


def is_joint(model: Any) -> bool:
    """Whether ``model`` scores an episode's candidates together (it needs each row's episode)."""
    return isinstance(model, Pipeline) and isinstance(model[-1], JointLogit)


def fit(model: Any, X: FloatArray, y: NDArray[np.int64], groups: NDArray[np.int64] | None = None) -> Any:
    """``model.fit(X, y)``; a joint model also gets each row's episode (``groups``, None: one episode)."""
    if is_joint(model):
        return model.fit(X, y, **{f"{model.steps[-1][0]}__groups": groups})
    return model.fit(X, y)


def scores(model: Any, X: FloatArray, groups: NDArray[np.int64] | None = None) -> FloatArray:
    """Higher is more likely chosen: P(chosen) for learned models, the baseline's score otherwise.
    ``groups``: each row's episode, for a joint model (None: the rows are one episode)."""
    if is_joint(model):
        return np.asarray(model.predict_proba(X, groups=groups))[:, 1]
    if hasattr(model, "predict_proba") and not isinstance(model, _Baseline):
        return np.asarray(model.predict_proba(X))[:, 1]
    return np.asarray(model.decision_function(X), dtype=np.float64)
