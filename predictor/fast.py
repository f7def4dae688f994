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
#: Magnitudes below this are zero in the matrix products. A VAP far from the gaze (exp(-d²/2σ²) for
#: d > ~8σ) times a small support-vector value underflows to a subnormal number, which the CPU
#: handles in microcode: on the study's windows that made each product ~9x slower. Dropping them
#: changes a kernel exponent by at most W x 1e-15, far below float32's own rounding.
FLUSH_BELOW = 1e-15
#: Kernel exponents below this are clamped (exp(-60) = 9e-27) so exp yields no subnormals either.
MIN_EXPONENT = -60.0


@dataclass(frozen=True)
class _Pair:
    """One SVC and its calibrator. ``support_aug`` is ``[2γ s, -γ‖s‖², -γ]`` (one row per support
    vector), so ``[x, 1, ‖x‖²] · support_aug = -γ‖x - s‖²`` comes out of a single matrix product."""

    support_aug: FloatArray
    dual: FloatArray
    intercept: float
    calibrator: Any


def _pair(svc: Any, calibrator: Any, dtype: type) -> _Pair:
    if not isinstance(svc, SVC) or svc.kernel != "rbf" or list(svc.classes_) != [0, 1]:
        raise TypeError(f"expected a binary RBF SVC, got {svc!r}")
    sv = np.asarray(svc.support_vectors_, dtype=np.float64)
    g = float(svc._gamma)
    aug = np.hstack([2 * g * sv, -g * np.einsum("ij,ij->i", sv, sv)[:, None], np.full((len(sv), 1), -g)])
    aug[np.abs(aug) < FLUSH_BELOW] = 0.0
    return _Pair(
        np.ascontiguousarray(aug.T, dtype=dtype),
        svc.dual_coef_[0].astype(dtype),
        float(svc.intercept_[0]),
        calibrator,
    )


@dataclass(frozen=True)
class FastCalibratedSVC:
    """P(chosen) of a fitted calibrated binary RBF SVC; ``dtype`` of the matrix product."""

    pairs: tuple[_Pair, ...]
    dtype: type = np.float32

    @classmethod
    def from_fitted(cls, model: CalibratedClassifierCV, dtype: type = np.float32) -> FastCalibratedSVC:
        if list(model.classes_) != [0, 1]:
            raise TypeError(f"expected classes [0, 1], got {list(model.classes_)}")
        pairs = tuple(_pair(cc.estimator, cc.calibrators[0], dtype) for cc in model.calibrated_classifiers_)
        return cls(pairs, dtype)

    def augment(self, X: FloatArray) -> FloatArray:
        X = np.asarray(X)
        aug = np.empty((len(X), X.shape[1] + 2), dtype=self.dtype)
        aug[:, :-2] = X
        aug[:, -2] = 1.0
        aug[:, -1] = np.einsum("ij,ij->i", X, X, dtype=np.float64)  # ‖x‖² accumulated in float64
        np.copyto(aug, 0.0, where=np.abs(aug) < FLUSH_BELOW)
        return aug

    def decision(self, pair: _Pair, X_aug: FloatArray) -> FloatArray:
        k = X_aug @ pair.support_aug
        np.clip(k, MIN_EXPONENT, 0.0, out=k)  # -γ‖x - s‖² <= 0; rounding may push it just above
        np.exp(k, out=k)
        return (k @ pair.dual).astype(np.float64) + pair.intercept

    def decisions(self, X: FloatArray) -> FloatArray:
        """The first pair's SVC decision value of each row of ``X``."""
        out = np.empty(len(X))
        for start in range(0, len(X), CHUNK_ROWS):
            chunk = self.augment(X[start : start + CHUNK_ROWS])
            out[start : start + len(chunk)] = self.decision(self.pairs[0], chunk)
        return out

    def proba(self, X: FloatArray) -> FloatArray:
        """P(chosen = 1) of each row of (already transformed) ``X``."""
        out = np.zeros(len(X))
        for start in range(0, len(X), CHUNK_ROWS):
            chunk = self.augment(X[start : start + CHUNK_ROWS])
            for pair in self.pairs:
                out[start : start + len(chunk)] += pair.calibrator.predict(self.decision(pair, chunk))
        return out / len(self.pairs)


def svc_decision(svc: SVC, X: FloatArray) -> FloatArray:
    """A fitted binary RBF SVC's ``decision_function`` as float64 matrix products: libsvm's values
    to ~1e-12 (``tests/unit/predictor/test_predictor_fast.py``), without its per-row loop."""
    return FastCalibratedSVC((_pair(svc, None, np.float64),), np.float64).decisions(X)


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
