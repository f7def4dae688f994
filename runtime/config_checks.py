"""Checks of a built config that span keys or look at this host, each naming the key's file and line.

:func:`check_bus` holds for every config: a TLS section needs TLS endpoints (zenoh would otherwise
run the session in plain TCP without a word) and a TLS endpoint needs the TLS section.
:func:`check_security_files` holds on the host that runs ``blockcopy run`` (the launcher and the
router): every file ``bus.security`` names exists and holds what it should, so that a missing
certificate is a config error, not a traceback from inside zenoh.
"""

from __future__ import annotations

from pathlib import Path

from runtime.endpoints import Endpoint
from runtime.schema import ConfigError, Located
from runtime.security import Credentials, SecurityError, SecuritySection

#: Bytes of a security file read at most (a certificate chain or a user list is a few kB).
HEAD_BYTES = 64 * 1024


class _Where:
    """Raises :class:`ConfigError` at a key's file and line in the located tree."""

    def __init__(self, tree: Located, source: str):
        self.tree, self.source = tree, source

    def locate(self, path: str) -> tuple[str, int | None]:
        """The file (or ``--set``) and line of ``path``, else of its nearest given parent."""
        node = self.tree
        found = (node.origin or self.source, node.line)
        for part in path.split("."):
            if not isinstance(node.value, dict) or part not in node.value:
                break
            node = node.value[part]
            found = (node.origin or self.source, node.line if node.line is not None else found[1])
        return found

    def fail(self, path: str, problem: str, at: str | None = None) -> ConfigError:
        return ConfigError(*self.locate(at or path), path, problem)


def check_bus(
    listen: str, connect: list[str], security: SecuritySection | None, tree: Located, source: str
) -> None:
    """TLS on the bus exactly when the endpoints are ``tls/``; raise :class:`ConfigError` otherwise."""
    where = _Where(tree, source)
    tls = security is not None and security.tls is not None
    protocol = Endpoint.parse(listen).protocol
    if tls and protocol != "tls":
        raise where.fail(
            "bus.listen",
            f"got {listen!r} with bus.security.tls: the session would run in plain TCP;"
            " allowed: tls/<host>:<port>",
        )
    if not tls and protocol == "tls":
        raise where.fail("bus.listen", f"got {listen!r} without bus.security.tls; allowed: tcp/<host>:<port>")
    for i, endpoint in enumerate(connect):
        if Endpoint.parse(endpoint, lowest_port=1).protocol != protocol:
            raise where.fail(
                f"bus.connect[{i}]",
                f"got {endpoint!r}; allowed: {protocol}/<host>:<port>, as bus.listen",
                "bus.connect",
            )


def _read_head(where: _Where, key: str, path: str) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read(HEAD_BYTES)
    except OSError as err:
        raise where.fail(
            key, f"got {path!r}: cannot read ({err.strerror}); allowed: a readable file"
        ) from err


def _pem(where: _Where, key: str, path: str, block: str) -> None:
    head = _read_head(where, key, path)
    if b"-----BEGIN " not in head or f"{block}-----".encode() not in head:
        raise where.fail(key, f"got {path!r}: no PEM {block} in it; allowed: a PEM {block.lower()} file")


def _users(where: _Where, key: str, path: str) -> None:
    for n, line in enumerate(_read_head(where, key, path).splitlines(), 1):
        user, sep, password = line.strip().partition(b":")
        if line.strip() and not (sep and user and password):
            raise where.fail(
                key, f"got {path!r}: line {n} is not user:password; allowed: one user:password a line"
            )


def _credentials(where: _Where, key: str, directory: str, roles: list[str]) -> None:
    if not Path(directory).is_dir():
        raise where.fail(
            key, f"got {directory!r}: not a directory; allowed: a directory of <role>.cred files"
        )
    for role in roles:
        try:
            creds = Credentials.from_file(Path(directory) / f"{role}.cred")
        except SecurityError as err:
            raise where.fail(key, f"{err}; allowed: one line {role}:password") from err
        if creds.user != role:
            raise where.fail(key, f"{role}.cred: user {creds.user!r}; allowed: {role!r} (the role's name)")


def check_security_files(
    security: SecuritySection | None, local_roles: list[str], tree: Located, source: str
) -> None:
    """The router's and the local roles' security files; raise :class:`ConfigError` naming the key.

    ``local_roles``: the roles this host starts, the launcher among them; each needs its
    ``<role>.cred`` in ``auth.credentials_dir`` (roles started on other PCs keep theirs there).
    """
    if security is None:
        return
    where = _Where(tree, source)
    router = "the router (started by blockcopy run on this host) needs it"
    if security.tls is not None:
        tls = security.tls
        _pem(where, "bus.security.tls.ca", tls.ca, "CERTIFICATE")
        if tls.cert is None or tls.key is None:
            raise where.fail("bus.security.tls.cert", f"missing: {router}; allowed: cert and key files")
        _pem(where, "bus.security.tls.cert", tls.cert, "CERTIFICATE")
        _pem(where, "bus.security.tls.key", tls.key, "PRIVATE KEY")
    if security.auth is not None:
        auth = security.auth
        if auth.dictionary_file is None:
            raise where.fail(
                "bus.security.auth.dictionary_file",
                f"missing: {router}; allowed: a file of user:password lines",
            )
        _users(where, "bus.security.auth.dictionary_file", auth.dictionary_file)
        _credentials(where, "bus.security.auth.credentials_dir", auth.credentials_dir, local_roles)
