"""The secured bus on loopback: TLS, user/password authentication and per-role access control.

The router runs in this process with the router role's own config (:func:`runtime.router.router_config`);
the roles are real client sessions opened by :class:`Bus`. Certificates come from ``openssl``.
"""

from __future__ import annotations

import shutil
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from runtime.bus import Bus, BusSettings
from runtime.clock import SessionClock
from runtime.config import SessionConfig, load_config_text
from runtime.experimenter import ExperimenterDesk, request
from runtime.launcher import free_port
from runtime.messages import ExperimenterRequest
from runtime.role import SessionInfo
from runtime.router import router_config
from runtime.security import ClientSecurity, Credentials, client_security
from tests.support.pki import make_pki
from tests.support.roles import wait_for

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl CLI")
#: A put waits for room instead of dropping (zenoh's default): every own message must arrive.
BLOCK = zenoh.CongestionControl.BLOCK


def secured_config(d: Path, port: int) -> SessionConfig:
    return load_config_text(
        f"""
bus:
  listen: tls/localhost:{port}
  security:
    tls: {{ca: {d}/ca.pem, cert: {d}/router.pem, key: {d}/router-key.pem}}
    auth: {{credentials_dir: {d}/creds, dictionary_file: {d}/users.txt}}
    acl: true
""",
        "test",
    )


@pytest.fixture(scope="module")
def bus_setup(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[SessionConfig, str]]:
    d = tmp_path_factory.mktemp("pki")
    make_pki(d)  # subprocesses first: never fork after opening a zenoh session
    port = free_port()
    config = secured_config(d, port)
    endpoint = f"tls/localhost:{port}"
    info = SessionInfo("sec", time.time_ns(), 1.0, (endpoint,), str(d), config.to_json())
    with zenoh.open(router_config(info, config)):
        yield config, endpoint


def settings(endpoint: str, security: ClientSecurity | None) -> BusSettings:
    return BusSettings("sec", (endpoint,), security=security)


def clock() -> SessionClock:
    return SessionClock(time.time_ns())


@pytest.mark.parametrize("who", ["no credentials", "wrong password", "no TLS"])
def test_unauthenticated_peer_cannot_connect(bus_setup: tuple[SessionConfig, str], who: str) -> None:
    config, endpoint = bus_setup
    assert config.bus.security is not None and config.bus.security.tls is not None
    ca = config.bus.security.tls.ca
    security = {
        "no credentials": ClientSecurity(ca, None),
        "wrong password": ClientSecurity(ca, Credentials("optitrack", "guess")),
        "no TLS": client_security(config.bus.security, "optitrack"),
    }[who]
    if who == "no TLS":
        endpoint = endpoint.replace("tls/", "tcp/")
    with pytest.raises(zenoh.ZError), Bus(settings(endpoint, security), "optitrack", clock()):
        pass


def test_each_role_publishes_only_its_own_keys(bus_setup: tuple[SessionConfig, str]) -> None:
    config, endpoint = bus_setup
    sec = config.bus.security
    received: list[tuple[str, bytes]] = []
    with Bus(settings(endpoint, client_security(sec, "recorder")), "recorder", clock()) as recorder:
        keys = recorder.keys
        for key in (keys.all_data, keys.all_status, keys.control):
            recorder.subscribe_raw(key, lambda k, p: received.append((k, p)))
        with (
            Bus(settings(endpoint, client_security(sec, "optitrack")), "optitrack", clock()) as optitrack,
            Bus(settings(endpoint, client_security(sec, "eyetracker")), "eyetracker", clock()) as eyetracker,
        ):
            assert recorder.wait_for_role("optitrack", 5.0)  # liveliness passes the access control
            scene_seen: list[tuple[str, bytes]] = []
            eyetracker.subscribe_raw(keys.all_scene, lambda k, p: scene_seen.append((k, p)))
            scene = keys.scene("/scene/update")
            deadline = time.monotonic() + 10  # the eye tracker's subscription reaches the router
            while (scene, b"probe") not in scene_seen and time.monotonic() < deadline:
                recorder.session.put(scene, b"probe", congestion_control=BLOCK)
                time.sleep(0.05)
            scene_seen.clear()
            for _ in range(5):
                optitrack.session.put(keys.data("optitrack", "pose"), b"own", congestion_control=BLOCK)
                optitrack.session.put(keys.data("eyetracker", "gaze"), b"forged", congestion_control=BLOCK)
                optitrack.session.put(keys.status("eyetracker"), b"forged", congestion_control=BLOCK)
                optitrack.session.put(keys.control, b"forged", congestion_control=BLOCK)
                eyetracker.session.put(keys.data("eyetracker", "gaze"), b"own", congestion_control=BLOCK)
                recorder.session.put(scene, b"own", congestion_control=BLOCK)  # the live scene: its only
                optitrack.session.put(scene, b"forged", congestion_control=BLOCK)
            wait_for(
                lambda: (
                    received.count((keys.data("optitrack", "pose"), b"own")) == 5
                    and received.count((keys.data("eyetracker", "gaze"), b"own")) == 5
                    and scene_seen.count((scene, b"own")) == 5
                ),
                10,
                "every own message",
            )
            time.sleep(0.2)  # a forged message let through would have arrived by now
    assert received.count((keys.data("optitrack", "pose"), b"own")) == 5
    assert received.count((keys.data("eyetracker", "gaze"), b"own")) == 5
    assert not [r for r in received if r[1] == b"forged"]
    assert any(k == keys.status("optitrack") for k, _ in received)  # its own heartbeat
    assert scene_seen == [(scene, b"own")] * 5


def test_clock_syncs_across_the_secured_bus(bus_setup: tuple[SessionConfig, str]) -> None:
    config, endpoint = bus_setup
    sec = config.bus.security
    launcher_clock = clock()
    skewed = SessionClock(launcher_clock.epoch_ns, 1.0, lambda: time.time_ns() + 250_000_000)
    with (
        Bus(
            settings(endpoint, client_security(sec, "launcher")), "launcher", launcher_clock, serve_clock=True
        ),
        Bus(settings(endpoint, client_security(sec, "game")), "game", skewed) as game,
    ):
        assert game.counters["clock_syncs"] == 1
    assert skewed.offset_ns == pytest.approx(-250_000_000, abs=5_000_000)


def serve_until(desk: ExperimenterDesk, stop: threading.Event) -> None:
    while not stop.is_set():
        desk.serve()
        time.sleep(0.01)


def test_only_the_experimenter_may_ask_the_launcher(bus_setup: tuple[SessionConfig, str]) -> None:
    config, endpoint = bus_setup
    sec = config.bus.security
    recorded: list[tuple[str, str]] = []
    desk = ExperimenterDesk(
        lambda kind: None, lambda kind, detail: recorded.append((kind, detail)), time.monotonic
    )
    stop = threading.Event()
    with Bus(
        settings(endpoint, client_security(sec, "launcher")), "launcher", clock(), serve_clock=True
    ) as bus:
        bus.serve(bus.keys.request, desk.on_query)
        serving = threading.Thread(target=serve_until, args=(desk, stop))
        serving.start()
        try:
            note = ExperimenterRequest(t_ns=0, command="annotate", text="hello", client="test")
            answers = {}
            for user in ("experimenter", "viewer", "participant", "game"):
                conf = settings(endpoint, client_security(sec, user)).zenoh_config()
                with zenoh.open(conf) as z:
                    answers[user] = request(z, bus.keys.request, note, timeout_s=2.0)
        finally:
            stop.set()
            serving.join()
    assert answers["experimenter"] is not None and answers["experimenter"].accepted
    assert answers["viewer"] is not None and answers["viewer"].accepted
    assert answers["participant"] is None and answers["game"] is None  # never reached the launcher
    assert recorded == [("annotation", "test: hello")] * 2
