"""The predictor role: live pick and place intent at every gaze sample.

Subscribes to ``fusion/gaze`` and ``game/state``; publishes on ``intent/pick`` while the gripper is
empty and on ``intent/place`` while it holds a piece (see :class:`~predictor.live.LivePredictor`).
"""

from __future__ import annotations

import logging
from pathlib import Path

from threadpoolctl import threadpool_limits

from predictor.errors import PredictorError
from predictor.live import LivePredictor
from predictor.online import OnlineScorer
from predictor.persist import load_models
from runtime import keys
from runtime.bus import Inbox
from runtime.messages import GameState, ScreenGaze
from runtime.role import RoleContext

log = logging.getLogger(__name__)

#: Messages taken from the queue at once. When the role is behind, every gaze sample still enters
#: the distance history, but only those within ``STALE_S`` of the newest of a batch are predicted.
MAX_BATCH = 64
#: A gaze sample this far (real time) behind the newest one in hand is not predicted: the robot
#: needs the intent now, and predicting the backlog would only fall further behind.
STALE_S = 0.1


def load_live_predictor(model_dir: Path, model: str = "svm") -> LivePredictor:
    models, params, _ = load_models(model_dir)
    scorers = {
        action: OnlineScorer.from_models(models, params, action, model) for action in ("pick", "place")
    }
    return LivePredictor(scorers)


def main(ctx: RoleContext) -> int:
    cfg = ctx.config.roles.predictor
    assert cfg is not None
    if cfg.model == "auto":
        log.error("predictor: model 'auto' must be resolved by the launcher before the role starts")
        return 2
    try:
        predictor = load_live_predictor(Path(cfg.model), cfg.scorer)
    except PredictorError as err:
        log.error("predictor: cannot load %s: %s", cfg.model, err)
        return 2
    # One BLAS thread: the matrices are small, and a second thread spinning on a busy 2-core
    # machine turns a 0.03 ms product into milliseconds (measured: p99 0.08 ms vs 5.9 ms).
    with threadpool_limits(1), ctx.open_bus() as bus:
        pubs = {
            "pick": bus.publisher(keys.INTENT_PICK),
            "place": bus.publisher(keys.INTENT_PLACE),
        }
        inbox: Inbox[GameState | ScreenGaze] = bus.inbox(keys.GAME_STATE, keys.FUSION_GAZE)
        bus.set_state("ready", f"model {cfg.model} ({cfg.scorer})")
        stale_ns = round(STALE_S * 1e9 * ctx.info.time_scale)
        for batch in inbox.batches(ctx.stop, timeout_s=0.1, limit=MAX_BATCH):
            newest_ns = max((m.t_ns for m in batch if isinstance(m, ScreenGaze)), default=0)
            for msg in batch:
                if isinstance(msg, GameState):
                    predictor.on_state(msg)
                    continue
                # Samples that came together (a burst from a loaded machine) are all predicted;
                # only those already stale next to the newest are skipped, to catch up.
                fresh = msg.t_ns >= newest_ns - stale_ns
                out_of_order, restarts = predictor.grid.out_of_order, predictor.clock_restarts
                prediction = predictor.on_gaze(msg, predict=fresh)
                if predictor.clock_restarts > restarts:
                    bus.count("gaze_clock_restarts")
                    log.warning(
                        "gaze sample seq %d at %d ns is over %.1f s older than the newest: "
                        "the distance history starts again from it",
                        msg.seq,
                        msg.t_ns,
                        predictor.CLOCK_BACK_NS / 1e9,
                    )
                if predictor.grid.out_of_order > out_of_order:
                    # not put on the grid: no newer than the sample before it
                    bus.count("gaze_out_of_order")
                    if out_of_order == 0:
                        log.warning(
                            "gaze sample seq %d at %d ns is no newer than the one before: "
                            "left out of the history (counted as gaze_out_of_order)",
                            msg.seq,
                            msg.t_ns,
                        )
                if not fresh:
                    bus.count("predictions_skipped_behind")
                if prediction is not None:
                    pubs[prediction.action].publish(prediction)
                    bus.count(f"predicted_{prediction.action}")
    return 0
