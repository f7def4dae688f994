"""Bus endpoints as a config names them: ``<protocol>/<host>:<port>``, checked before zenoh sees them."""

from __future__ import annotations

import re
from dataclasses import dataclass

#: The protocols a session's router listens on: plain TCP, or TLS (with ``bus.security.tls``).
PROTOCOLS = ("tcp", "tls")
LISTEN_ALLOWED = "tcp/<host>:<port> or tls/<host>:<port>, port 0-65535 (0: a free port)"
CONNECT_ALLOWED = "tcp/<host>:<port> or tls/<host>:<port>, port 1-65535"

_HOST = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9]([A-Za-z0-9.-]{0,251}[A-Za-z0-9])?)$")


class EndpointError(ValueError):
    """An endpoint that does not parse; the message says what is wrong."""


@dataclass(frozen=True)
class Endpoint:
    protocol: str
    host: str
    port: int

    @classmethod
    def parse(cls, text: str, lowest_port: int = 0) -> Endpoint:
        """``lowest_port`` 0: a listening endpoint may ask for a free port; 1 to connect."""
        protocol, slash, address = text.partition("/")
        if not slash or protocol not in PROTOCOLS:
            raise EndpointError(f"protocol {protocol!r} is not one of {', '.join(PROTOCOLS)}")
        host, colon, port = address.rpartition(":")
        if not colon or not _HOST.match(host):
            raise EndpointError(f"host {host or address!r} is not an address or a name")
        digits = port.isascii() and port.isdigit() and len(port) <= 5
        if not digits or not lowest_port <= int(port) <= 65535:
            raise EndpointError(f"port {port[:20]!r} is not {lowest_port}-65535")
        return cls(protocol, host, int(port))

    def __str__(self) -> str:
        return f"{self.protocol}/{self.host}:{self.port}"


def listen_problem(text: str) -> str | None:
    """``None`` for a good listening endpoint, else ``"got ...: why; allowed: ..."`` (a key's ``check``)."""
    try:
        Endpoint.parse(text)
    except EndpointError as err:
        return f"got {text[:80]!r}: {err}; allowed: {LISTEN_ALLOWED}"
    return None


def connect_problem(texts: list[str]) -> str | None:
    """As :func:`listen_problem` for a list of endpoints to connect to, naming the first bad one."""
    for i, text in enumerate(texts):
        try:
            Endpoint.parse(text, lowest_port=1)
        except EndpointError as err:
            return f"[{i}]: got {text[:80]!r}: {err}; allowed: {CONNECT_ALLOWED}"
    return None
