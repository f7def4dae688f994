"""Scoring the candidates of one moment, for the live predictor: the offline rows and transformers.

The live predictor keeps the newest ``W`` distances per object and the context from the newest
game state (via :class:`~predictor.candidates.BlockCopyRules`); :class:`OnlineScorer` builds the
same rows as :mod:`predictor.rows` and runs the same fitted pipeline, with the SVM's fast path.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from predictor.candidates import PickContext, PlaceContext
from predictor.dataset import Action
from predictor.errors import PredictorError
from predictor.fast import FastPipeline
from predictor.models import FeatureParams
from predictor.rows import max_partners, row_layout
from predictor.series import FloatArray


@dataclass(frozen=True)
class OnlineScorer:
    """P(chosen) per candidate from a fitted model (``model`` names it in the saved set)."""

    action: Action
    params: FeatureParams
    pipeline: Any
    fast: FastPipeline | None
    model: str

    @classmethod
    def from_models(
        cls,
        models: Mapping[str, Mapping[str, Any]],
        params: FeatureParams,
        action: Action,
        model: str = "svm",
    ) -> OnlineScorer:
        try:
            pipe = models[action][model]
        except KeyError as err:
            raise PredictorError(
                f"no {action!r} model {model!r}; have {sorted(models.get(action, {}))}"
            ) from err
        fast = FastPipeline.from_pipeline(pipe) if model == "svm" else None
        return cls(action, params, pipe, fast, model)

    def rows(self, context: PickContext | PlaceContext, windows_mm: Mapping[str, FloatArray]) -> FloatArray:
        """The candidate rows; ``windows_mm[id]``: the newest ``W`` distances (mm, NaN in gaps)."""
        w = self.params.window
        gap = np.full(w, np.nan)
        k = max_partners(context)
        out = []
        for i in range(len(context.candidates)):
            ids, extra = row_layout(context, i, k)
            parts = [gap if o is None else np.asarray(windows_mm.get(o, gap), dtype=np.float64) for o in ids]
            for o, p in zip(ids, parts, strict=True):
                if p.shape != (w,):
                    raise PredictorError(f"window of {o!r} has shape {p.shape}, expected ({w},)")
            out.append(np.concatenate([*parts, extra]))
        return np.vstack(out)

    def probabilities(
        self, context: PickContext | PlaceContext, windows_mm: Mapping[str, FloatArray]
    ) -> dict[str, float]:
        """Each candidate's P(chosen), by object id."""
        if not context.candidates:
            return {}
        X = self.rows(context, windows_mm)
        p = self.fast.proba(X) if self.fast is not None else self.pipeline.predict_proba(X)[:, 1]
        return dict(zip(context.candidates, map(float, p), strict=True))
