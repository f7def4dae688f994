"""``blockcopy control SESSION COMMAND [TEXT]``: the experimenter's controls from any lab PC.

``SESSION`` is the session's ``session.json`` (the launcher writes it into the session's
directory; copy it to another PC as for ``blockcopy join``), that directory, or a session id
(looked for under ``recordings/*/``). The request goes to the launcher through the session's
router (:mod:`runtime.experimenter`); on a secured bus as the user ``experimenter``, with
``experimenter.cred`` from the credentials directory. Prints the launcher's answer; exits 0 when
the request was done, 1 when it was refused, 3 when no launcher answered.
"""

from __future__ import annotations

import getpass
import socket
import sys
from pathlib import Path

import zenoh

from runtime.bus import BusSettings
from runtime.config import load_config_json
from runtime.experimenter import REPLY_TIMEOUT_S, request
from runtime.keys import SessionKeys
from runtime.messages import ExperimenterCommand, ExperimenterRequest
from runtime.role import SessionInfo
from runtime.security import SecurityError, client_security

EXIT_REFUSED = 1
EXIT_NO_ANSWER = 3
#: The access control's user for these requests (``bus.security``; docs/deployment.md).
EXPERIMENTER = "experimenter"


class ControlError(Exception):
    """A session that cannot be found or joined."""


def find_session(session: str, search_root: Path = Path("recordings")) -> Path:
    """The ``session.json`` of ``session`` (a file, a session directory or a session id)."""
    path = Path(session)
    if path.is_file():
        return path
    if (path / "session.json").is_file():
        return path / "session.json"
    found = sorted(search_root.glob(f"*/{session}/session.json"))
    if len(found) == 1:
        return found[0]
    if found:
        raise ControlError(f"session id {session!r} is in more than one place: {', '.join(map(str, found))}")
    raise ControlError(
        f"{session}: not a session.json, a session directory, or a session id under {search_root}/*/"
    )


def settings_for(info: SessionInfo, user: str = EXPERIMENTER) -> BusSettings:
    config = load_config_json(info.config_json)
    security = client_security(config.bus.security, user)
    return BusSettings(info.session_id, info.connect, info.multicast_scouting, security)


def client_name() -> str:
    return f"{getpass.getuser()}@{socket.gethostname()} (blockcopy control)"


def control_main(
    session: str, command: ExperimenterCommand, text: str, timeout_s: float = REPLY_TIMEOUT_S
) -> int:
    try:
        info = SessionInfo.from_json(find_session(session).read_text())
        settings = settings_for(info)
    except (ControlError, SecurityError, OSError, ValueError) as err:
        print(f"blockcopy control: {err}", file=sys.stderr)
        return 2
    req = ExperimenterRequest(t_ns=0, command=command, text=text, client=client_name())
    try:
        with zenoh.open(settings.zenoh_config()) as z:
            reply = request(z, SessionKeys(info.session_id).request, req, timeout_s)
    except zenoh.ZError as err:
        print(f"blockcopy control: cannot join session {info.session_id}: {err}", file=sys.stderr)
        return EXIT_NO_ANSWER
    if reply is None:
        print(
            f"blockcopy control: no answer from session {info.session_id}'s launcher within {timeout_s:.0f} s"
            f" (is it running? endpoints: {', '.join(info.connect)})",
            file=sys.stderr,
        )
        return EXIT_NO_ANSWER
    trial = "no trial" if reply.trial < 0 else f"trial {reply.trial}{' (paused)' if reply.paused else ''}"
    print(f"{'done' if reply.accepted else 'refused'}: {reply.detail} [{trial}]")
    return 0 if reply.accepted else EXIT_REFUSED
