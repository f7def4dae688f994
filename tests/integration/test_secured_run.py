"""``blockcopy run`` of a secured config (TLS, passwords, access control), exactly as
docs/deployment.md sets it up: the launcher waits for the router it started before it connects."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from runtime.launcher import free_port
from runtime.messages import GameEvent
from runtime.recording import read_messages
from tests.support.pki import make_pki
from tests.support.sessions import REPO, run_session

pytestmark = [pytest.mark.slow, pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl")]


def secured(tmp_path: Path, listen: str) -> Path:
    """configs/ci.yaml with the documented ``bus.security`` section."""
    d = tmp_path / "pki"
    d.mkdir()
    make_pki(d)
    text = (REPO / "configs" / "ci.yaml").read_text() + (
        f"\nbus:\n  listen: {listen}\n  security:\n"
        f"    tls: {{ca: {d}/ca.pem, cert: {d}/router.pem, key: {d}/router-key.pem}}\n"
        f"    auth: {{credentials_dir: {d}/creds, dictionary_file: {d}/users.txt}}\n"
        "    acl: true\n"
    )
    path = tmp_path / "secured.yaml"
    path.write_text(text)
    return path


def test_a_secured_session_starts_and_completes(tmp_path: Path) -> None:
    config = secured(tmp_path, f"tls/localhost:{free_port()}")
    result = run_session(config, tmp_path / "out", timeout=240)
    assert result.returncode == 0, result.stderr[-3000:]
    (path,) = sorted((tmp_path / "out").rglob("*.mcap"))
    events = [r.message for r in read_messages(path) if isinstance(r.message, GameEvent)]
    assert any(e.kind == "trial_complete" and e.complete_cells == 24 for e in events)


def test_a_router_that_never_listens_is_named(tmp_path: Path) -> None:
    """A port another program holds: the router cannot listen; the launcher says where, and ends."""
    import socket

    with socket.socket() as other:
        other.bind(("127.0.0.1", 0))
        other.listen()
        port = other.getsockname()[1]
        config = secured(tmp_path, f"tls/127.0.0.1:{port}")
        result = run_session(config, tmp_path / "out", "session.startup_timeout_s=5", timeout=120)
    assert result.returncode != 0
    assert f"127.0.0.1:{port}" in result.stderr, result.stderr[-2000:]
    assert "Traceback" not in result.stderr, result.stderr[-2000:]
