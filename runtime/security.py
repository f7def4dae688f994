"""A session bus across machines: TLS, user/password authentication and per-role access control.

With a ``bus.security`` section the router listens on TLS with its certificate, accepts only the
users of its dictionary file (``user:password`` per line) and, with ``acl: true``, lets each user
(a role's name) publish only its own keys; everyone may subscribe to the session's keys. Roles
then open *client* sessions to the router, never peer sessions: peers would connect to each other
directly, around the router and its access control. See ``docs/deployment.md``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh

from runtime.keys import SessionKeys
from runtime.streams import LAUNCHER, ROLES

#: Every process that opens a bus, and the data-key role chunks each may publish (from the role
#: table in runtime/streams.py).
PUBLISHERS: dict[str, tuple[str, ...]] = {r.name: r.key_chunks for r in (LAUNCHER, *ROLES)}
#: The users who may ask the launcher to pause, redo, abort or annotate (runtime/experimenter.py):
#: the experimenter at a terminal (``blockcopy control``) and the live view, on their behalf.
EXPERIMENTERS = ("experimenter", "viewer")
#: The user who publishes the live scene (``@scene/*``): the recorder, which makes it.
SCENE_PUBLISHER = "recorder"


class SecurityError(Exception):
    """A security file that is missing or malformed."""


def _doc(text: str) -> dict[str, Any]:
    return {"doc": text}


@dataclass(frozen=True)
class TlsSection:
    ca: str = field(metadata=_doc("CA certificate (PEM) every process trusts"))
    cert: str | None = field(default=None, metadata=_doc("router host only: the router's certificate"))
    key: str | None = field(default=None, metadata=_doc("router host only: the router's private key"))

    def __post_init__(self) -> None:
        if (self.cert is None) != (self.key is None):
            raise ValueError("tls: give both cert and key (router host) or neither (other hosts)")


@dataclass(frozen=True)
class AuthSection:
    credentials_dir: str = field(metadata=_doc("directory of <role>.cred files, each one line role:password"))
    dictionary_file: str | None = field(
        default=None, metadata=_doc("router host only: every user, one role:password per line")
    )


@dataclass(frozen=True)
class SecuritySection:
    tls: TlsSection | None = field(default=None, metadata=_doc("TLS on the bus (endpoints tls/...)"))
    auth: AuthSection | None = field(default=None, metadata=_doc("user/password authentication"))
    acl: bool = field(default=False, metadata=_doc("each role may publish only its own keys"))

    def __post_init__(self) -> None:
        if self.acl and self.auth is None:
            raise ValueError("acl needs auth: the access rules match users by name")


@dataclass(frozen=True)
class Credentials:
    user: str
    password: str

    @classmethod
    def from_file(cls, path: Path | str) -> Credentials:
        try:
            line = Path(path).read_text().strip()
        except OSError as err:
            raise SecurityError(f"{path}: cannot read credentials ({err.strerror})") from err
        user, sep, password = line.partition(":")
        if not sep or not user or not password or "\n" in line:
            raise SecurityError(f"{path}: expected one line user:password")
        return cls(user, password)


@dataclass(frozen=True)
class ClientSecurity:
    """What one role needs to join a secured bus."""

    ca_path: str | None = None
    credentials: Credentials | None = None

    @classmethod
    def for_role(cls, section: SecuritySection, role: str) -> ClientSecurity:
        creds = None
        if section.auth is not None:
            creds = Credentials.from_file(Path(section.auth.credentials_dir) / f"{role}.cred")
            if creds.user != role:
                raise SecurityError(f"{role}.cred: user {creds.user!r} must be the role's name {role!r}")
        return cls(section.tls.ca if section.tls is not None else None, creds)

    def apply(self, conf: zenoh.Config) -> None:
        if self.ca_path is not None:
            _insert(conf, "transport/link/tls/root_ca_certificate", self.ca_path)
        if self.credentials is not None:
            _insert(conf, "transport/auth/usrpwd/user", self.credentials.user)
            _insert(conf, "transport/auth/usrpwd/password", self.credentials.password)


def _insert(conf: zenoh.Config, key: str, value: Any) -> None:
    conf.insert_json5(key, json.dumps(value))


def apply_router(conf: zenoh.Config, section: SecuritySection, session_id: str) -> None:
    """The router's side: its certificate, the user dictionary, the access control."""
    if section.tls is not None:
        if section.tls.cert is None or section.tls.key is None:
            raise SecurityError("the router needs bus.security.tls.cert and .key")
        _insert(conf, "transport/link/tls/listen_certificate", section.tls.cert)
        _insert(conf, "transport/link/tls/listen_private_key", section.tls.key)
        _insert(conf, "transport/link/tls/root_ca_certificate", section.tls.ca)
    if section.auth is not None:
        if section.auth.dictionary_file is None:
            raise SecurityError("the router needs bus.security.auth.dictionary_file")
        if not Path(section.auth.dictionary_file).is_file():
            raise SecurityError(f"{section.auth.dictionary_file}: no such dictionary file")
        _insert(conf, "transport/auth/usrpwd/dictionary_file", section.auth.dictionary_file)
    if section.acl:
        _insert(conf, "access_control", access_control(SessionKeys(session_id)))


def access_control(keys: SessionKeys) -> dict[str, Any]:
    """Deny by default; everyone may subscribe and receive; each user publishes only its keys (the
    recorder its live scene too); only the :data:`EXPERIMENTERS` may send the launcher requests."""
    p = keys.prefix
    readable = [keys.all_data, keys.all_status, keys.all_alive, keys.control, keys.clock, keys.all_scene]
    rules: list[dict[str, Any]] = [
        _rule(
            "subscribe",
            ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query", "query"],
            ["ingress", "egress"],
            readable,
        ),
        _rule(
            "receive",
            ["put", "delete", "reply", "liveliness_token", "declare_queryable"],
            ["egress"],
            readable,
        ),
        _rule("launcher-control", ["put"], ["ingress"], [keys.control]),
        _rule("launcher-clock", ["declare_queryable", "reply"], ["ingress"], [keys.clock]),
        _rule("launcher-requests", ["declare_queryable", "reply"], ["ingress"], [keys.request]),
        _rule("launcher-requests-in", ["query"], ["egress"], [keys.request]),
        _rule("experimenter-ask", ["query"], ["ingress"], [keys.request]),
        _rule("experimenter-answer", ["reply", "declare_queryable"], ["egress"], [keys.request]),
    ]
    policies: list[dict[str, Any]] = [
        {"id": "everyone", "rules": ["subscribe", "receive"], "subjects": list(PUBLISHERS)},
        {
            "id": "launcher",
            "rules": ["launcher-control", "launcher-clock", "launcher-requests", "launcher-requests-in"],
            "subjects": ["launcher"],
        },
        {
            "id": "experimenters",
            "rules": ["experimenter-ask", "experimenter-answer"],
            "subjects": list(EXPERIMENTERS),
        },
    ]
    for role, chunks in PUBLISHERS.items():
        own = [f"{p}/{chunk}/**" for chunk in chunks] + [keys.status(role)]
        if role == SCENE_PUBLISHER:
            own.append(keys.all_scene)  # its live copy of the scene it records, for the viewer
        rules.append(_rule(f"publish-{role}", ["put", "delete"], ["ingress"], own))
        rules.append(_rule(f"alive-{role}", ["liveliness_token"], ["ingress"], [keys.alive(role)]))
        policies.append(
            {"id": f"own-{role}", "rules": [f"publish-{role}", f"alive-{role}"], "subjects": [role]}
        )
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": [
            {"id": user, "usernames": [user]} for user in dict.fromkeys((*PUBLISHERS, *EXPERIMENTERS))
        ],
        "policies": policies,
    }


def _rule(rule_id: str, messages: list[str], flows: list[str], key_exprs: list[str]) -> dict[str, Any]:
    return {
        "id": rule_id,
        "permission": "allow",
        "messages": messages,
        "flows": flows,
        "key_exprs": key_exprs,
    }


def client_security(section: SecuritySection | None, role: str) -> ClientSecurity | None:
    """``role``'s side of the config's ``bus.security`` (None: an open bus)."""
    return None if section is None else ClientSecurity.for_role(section, role)
