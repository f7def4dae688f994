"""The assistance role: reads ``intent/pick``, ``intent/place`` and ``game/state``, and publishes the
robot's commands on ``assist/command`` under the trial's policy (:mod:`assist.policy`)."""

from __future__ import annotations

import logging

from assist.policy import AssistPolicy
from runtime import keys
from runtime.bus import Inbox
from runtime.messages import GameState, IntentPrediction
from runtime.role import RoleContext

log = logging.getLogger(__name__)


def main(ctx: RoleContext) -> int:
    policy = AssistPolicy(ctx.config)
    with ctx.open_bus() as bus:
        commands = bus.publisher(keys.ASSIST_COMMAND)
        inbox: Inbox[GameState | IntentPrediction] = bus.inbox(
            keys.GAME_STATE, keys.INTENT_PICK, keys.INTENT_PLACE
        )
        conditions = sorted({ctx.config.condition(i) for i in range(len(ctx.config.session.trials))})
        bus.set_state("ready", "policies " + ", ".join(conditions))
        for batch in inbox.batches(ctx.stop, timeout_s=0.1, limit=64):
            for msg in batch:
                command = policy.on_state(msg) if isinstance(msg, GameState) else policy.on_prediction(msg)
                if command is not None:
                    commands.publish(command)
                    bus.count("commands" if command.target_id is not None else "neutral")
    log.info("assist: %s", policy.counts)
    return 0
