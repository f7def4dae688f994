"""The calibrated RBF SVM's probabilities as matrix products, for millions of windows.

``CalibratedClassifierCV(SVC(kernel="rbf"))`` computes, per calibrated pair, the SVC decision
value ``f(x) = Σ_j α_j exp(-γ‖x - s_j‖²) + b`` (``α`` = ``dual_coef_``, ``s`` = ``support_vectors_``,
``b`` = ``intercept_``, ``γ`` = ``_gamma``, signs already those of the positive class) and maps it
through its calibrator; the pairs' probabilities are averaged. Here ``‖x - s‖²`` is expanded as
``‖x‖² + ‖s‖² - 2 x·s`` so a chunk of rows costs one matrix product; the calibrators are called on
the whole chunk's decision values at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from sklearn.calibration import CalibratedClassifierCV
from sklearn.pipeline import Pipeline
from sklearn.svm import SVC

from predictor.series import FloatArray

CHUNK_ROWS = 8192


@dataclass(frozen=True)
class _Pair:
    support: FloatArray
    support_sq: FloatArray
    dual: FloatArray
    intercept: float
    gamma: float
    calibrator: Any
    positive_first: bool


@dataclass(frozen=True)
class FastCalibratedSVC:
    """P(chosen) of a fitted calibrated binary RBF SVC; ``dtype`` of the inner products."""

    pairs: tuple[_Pair, ...]
    dtype: type = np.float32

    @classmethod
    def from_fitted(cls, model: CalibratedClassifierCV, dtype: type = np.float32) -> FastCalibratedSVC:
        pairs = []
        for cc in model.calibrated_classifiers_:
            svc = cc.estimator
            if not isinstance(svc, SVC) or svc.kernel != "rbf" or len(svc.classes_) != 2:
                raise TypeError(f"expected a binary RBF SVC inside the calibrator, got {svc!r}")
            sv = np.asarray(svc.support_vectors_, dtype=np.float64)
            pairs.append(_Pair(sv.astype(dtype), np.einsum("ij,ij->i", sv, sv), svc.dual_coef_[0].astype(np.float64),
                               float(svc.intercept_[0]), float(svc._gamma), cc.calibrators[0],
                               bool(model.classes_[1] == svc.classes_[1])))
        return cls(tuple(pairs), dtype)

    def decision(self, pair: _Pair, X: FloatArray) -> FloatArray:
        x_sq = np.einsum("ij,ij->i", X, X)
        dots = (X.astype(self.dtype) @ pair.support.T).astype(np.float64)
        sq = np.maximum(x_sq[:, None] + pair.support_sq[None, :] - 2.0 * dots, 0.0)
        return np.exp(-pair.gamma * sq) @ pair.dual + pair.intercept

    def proba(self, X: FloatArray) -> FloatArray:
        """P(chosen = 1) of each row of (already transformed) ``X``."""
        X = np.asarray(X, dtype=np.float64)
        out = np.zeros(len(X))
        for start in range(0, len(X), CHUNK_ROWS):
            chunk = X[start : start + CHUNK_ROWS]
            for pair in self.pairs:
                p = pair.calibrator.predict(self.decision(pair, chunk))
                out[start : start + len(chunk)] += p if pair.positive_first else 1.0 - p
        return out / len(self.pairs)


@dataclass(frozen=True)
class FastPipeline:
    """A fitted ``Pipeline(features, CalibratedClassifierCV(SVC))`` with the fast final step."""

    features: Any
    svm: FastCalibratedSVC

    @classmethod
    def from_pipeline(cls, pipe: Pipeline, dtype: type = np.float32) -> FastPipeline:
        return cls(pipe[:-1], FastCalibratedSVC.from_fitted(pipe[-1], dtype))

    def proba(self, X: FloatArray) -> FloatArray:
        return self.svm.proba(self.features.transform(X))
