"""The session's zenoh router: every role's peer session connects to it."""

from __future__ import annotations

import zenoh

from runtime.bus import zenoh_config
from runtime.role import RoleContext


def main(ctx: RoleContext) -> int:
    conf = zenoh_config("router", list(ctx.info.connect), [], ctx.info.multicast_scouting)
    with zenoh.open(conf):
        ctx.stop.wait()
    return 0
