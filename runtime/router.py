"""The session's zenoh router: every role's session connects to it.

With ``bus.security`` it listens on TLS, authenticates every connection against its user
dictionary and, with ``acl``, lets each role publish only its own keys (:mod:`runtime.security`).
"""

from __future__ import annotations

import zenoh

from runtime.bus import zenoh_config
from runtime.config import SessionConfig
from runtime.role import RoleContext, SessionInfo
from runtime.security import apply_router


def router_config(info: SessionInfo, config: SessionConfig) -> zenoh.Config:
    """The router's zenoh config: it listens on every endpoint the roles connect to."""
    conf = zenoh_config("router", list(info.connect), [], info.multicast_scouting)
    if config.bus.security is not None:
        apply_router(conf, config.bus.security, info.session_id)
    return conf


def main(ctx: RoleContext) -> int:
    with zenoh.open(router_config(ctx.info, ctx.config)):
        ctx.stop.wait()
    return 0
