"""A test PKI on loopback: a CA, the router's certificate for localhost, and a password per role,
made with the ``openssl`` CLI as docs/deployment.md makes them."""

from __future__ import annotations

import subprocess
from pathlib import Path

from runtime.security import EXPERIMENTERS, PUBLISHERS

SERVER_EXT = (
    "subjectAltName=DNS:localhost,IP:127.0.0.1\nbasicConstraints=CA:FALSE\nextendedKeyUsage=serverAuth\n"
)


def openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


def make_pki(d: Path) -> None:
    """A test CA and the router's certificate for localhost, as docs/deployment.md makes them."""
    openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj", "/CN=test CA",
            "-keyout", "ca-key.pem", "-out", "ca.pem", cwd=d)  # fmt: skip
    openssl("req", "-newkey", "rsa:2048", "-nodes", "-subj", "/CN=localhost",
            "-keyout", "router-key.pem", "-out", "router.csr", cwd=d)  # fmt: skip
    (d / "router.ext").write_text(SERVER_EXT)
    openssl("x509", "-req", "-in", "router.csr", "-CA", "ca.pem", "-CAkey", "ca-key.pem", "-CAcreateserial",
            "-days", "1", "-extfile", "router.ext", "-out", "router.pem", cwd=d)  # fmt: skip
    (d / "creds").mkdir()
    users = {user: f"secret-{user}" for user in (*PUBLISHERS, *EXPERIMENTERS)}
    (d / "users.txt").write_text("".join(f"{u}:{p}\n" for u, p in users.items()))
    for u, p in users.items():
        (d / "creds" / f"{u}.cred").write_text(f"{u}:{p}\n")
