"""Scoring the candidates of one moment, for the live predictor: the offline rows and transformers.

The live predictor keeps the newest ``W`` distances per object and the context from the newest
game state (via :class:`~predictor.candidates.BlockCopyRules`); :class:`OnlineScorer` builds the
same rows as :mod:`predictor.rows` and runs the same fitted pipeline, with the SVM's fast path
and the joint model's compiled call (:mod:`predictor.live_joint`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from predictor.candidates import PickContext, PlaceContext
from predictor.dataset import Action
from predictor.errors import PredictorError
from predictor.fast import FastPipeline
from predictor.live_joint import LiveJoint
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
    #: the joint model's compiled call (:mod:`predictor.live_joint`), None for any other model
    compiled: LiveJoint | None = None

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
        compiled = LiveJoint.of(pipe) if model == "joint" else None
        if compiled is not None:
            compiled.warm_up()  # compiled now, before the role says it is ready
        return cls(action, params, pipe, fast, model, compiled)

    def rows(self, context: PickContext | PlaceContext, windows_mm: Mapping[str, FloatArray]) -> FloatArray:
        """The candidate rows; ``windows_mm[id]``: the newest ``W`` distances (mm, NaN in gaps).
        Each object's window is copied once into a stack the rows index (a pick's partners repeat)."""
        stack, index, extra = self._stack(context, windows_mm)
        w = self.params.window
        out = np.empty((len(index), index.shape[1] * w + extra.shape[1]))
        out[:, : index.shape[1] * w] = stack[index].reshape(len(index), -1)
        out[:, index.shape[1] * w :] = extra
        return out

    def _stack(
        self, context: PickContext | PlaceContext, windows_mm: Mapping[str, FloatArray]
    ) -> tuple[FloatArray, NDArray[np.int64], FloatArray]:
        """(each used object's window, its last row a gap for padding and absences; the rows'
        index into it; the rows' context columns)."""
        w = self.params.window
        used, index, extra = _layout(context)
        stack = np.full((len(used) + 1, w), np.nan)
        for j, o in enumerate(used):
            if o in windows_mm:
                window = np.asarray(windows_mm[o], dtype=np.float64)
                if window.shape != (w,):
                    raise PredictorError(f"window of {o!r} has shape {window.shape}, expected ({w},)")
                stack[j] = window
        return stack, index, extra

    def probabilities(
        self, context: PickContext | PlaceContext, windows_mm: Mapping[str, FloatArray]
    ) -> dict[str, float]:
        """Each candidate's P(chosen), by object id."""
        if not context.candidates:
            return {}
        if self.compiled is not None:
            p = self.compiled.proba(*self._stack(context, windows_mm))
            return dict(zip(context.candidates, map(float, p), strict=True))
        X = self.rows(context, windows_mm)
        if self.fast is not None:
            p = self.fast.proba(X)
        else:  # the pipeline's steps called directly: Pipeline's own checks cost more than a step
            for _, step in self.pipeline.steps[:-1]:
                X = step.transform(X)
            p = self.pipeline.steps[-1][1].predict_proba(X)[:, 1]
        return dict(zip(context.candidates, map(float, p), strict=True))


@lru_cache(maxsize=8)
def _layout(context: PickContext | PlaceContext) -> tuple[tuple[str, ...], NDArray[np.int64], FloatArray]:
    """The rows' layout (:func:`~predictor.rows.row_layout`) of a context: the objects whose windows
    they hold, each row's index into those (``len(used)``: a gap), and the context columns. The
    context only changes with the game state, not at each gaze sample, so it is kept (read-only)."""
    k = max_partners(context)
    layouts = [row_layout(context, i, k) for i in range(len(context.candidates))]
    used = tuple(dict.fromkeys(o for ids, _ in layouts for o in ids if o is not None))
    at = {o: j for j, o in enumerate(used)}
    index = np.array([[len(used) if o is None else at[o] for o in ids] for ids, _ in layouts], dtype=np.int64)
    extra = np.array([e for _, e in layouts], dtype=np.float64).reshape(len(layouts), -1)
    index.flags.writeable = False
    extra.flags.writeable = False
    return used, index, extra
