"""Config loading: defaults, overrides, and a table of bad configs with their exact messages."""

from pathlib import Path

import pytest

from blockcopy.cli import main as cli_main
from runtime.config import load_config, load_config_json, load_config_text
from runtime.schema import ConfigError

REPO = Path(__file__).resolve().parents[3]


def test_defaults_follow_the_paper() -> None:
    c = load_config_text("{}", "empty.yaml")
    assert (c.screen.width_mm, c.screen.height_mm) == (885.6, 498.1)
    assert (c.screen.width_px, c.screen.height_px) == (1920, 1080)
    assert [t.practice for t in c.session.trials] == [True, False, False, False]
    assert c.game.gripper_s == 1.3
    assert c.roles.optitrack is not None and c.roles.optitrack.rate_hz == 120.0
    assert c.roles.eyetracker is not None and c.roles.eyetracker.rate_hz == 75.0
    assert c.roles.predictor is None


def test_roles_listed_are_the_roles_run() -> None:
    c = load_config_text("roles:\n  optitrack: {backend: natnet, rigid_body: 3}\n  recorder:\n", "x.yaml")
    assert c.roles.enabled() == ["recorder", "optitrack"]
    assert c.roles.optitrack is not None and c.roles.optitrack.rigid_body == 3


def test_overrides_and_json_round_trip() -> None:
    c = load_config_text(
        "{}", "x.yaml", ["session.time_scale=20", "roles.optitrack.natnet.command_port=1600"]
    )
    assert c.session.time_scale == 20.0
    assert c.roles.optitrack is not None and c.roles.optitrack.natnet.command_port == 1600
    assert load_config_json(c.to_json()) == c


BAD = [
    ("session:\n  time_scale: 500\n", "bad.yaml:2: session.time_scale: got 500.0; allowed: > 0 and <= 100"),
    ("session:\n  time_scale: fast\n", "bad.yaml:2: session.time_scale: got 'fast'; expected a number"),
    (
        "screen:\n  widht_mm: 3\n",
        "bad.yaml:2: screen.widht_mm: unknown key; allowed: width_mm, height_mm, width_px, height_px, pose",
    ),
    (
        "roles:\n  optitrack:\n    backend: vicon\n",
        "bad.yaml:3: roles.optitrack.backend: got 'vicon'; allowed: 'simulated', 'natnet', 'mouse', 'replay'",
    ),
    (
        "roles:\n  optitrack:\n    natnet: {mode: broadcast}\n",
        "bad.yaml:3: roles.optitrack.natnet.mode: got 'broadcast'; allowed: 'unicast', 'multicast'",
    ),
    (
        "roles:\n  camera: {}\n",
        "bad.yaml:2: roles.camera: unknown key; allowed: recorder, game, optitrack, eyetracker, handle,"
        " fusion, participant, predictor",
    ),
    (
        "session:\n  trials:\n    - {name: a, seed: -1}\n",
        "bad.yaml:3: session.trials[0].seed: got -1; allowed: >= 0",
    ),
    (
        "session:\n  trials:\n    - {seed: 1}\n",
        "bad.yaml:3: session.trials[0].name: missing; expected a string",
    ),
    (
        "screen:\n  pose:\n    origin_m: [1, 2]\n",
        "bad.yaml:3: screen.pose.origin_m: got 2 values; expected a list of 3 numbers",
    ),
    (
        "game:\n  rows: 3\n  cols: 3\n",
        "bad.yaml:2: game: rows × cols = 9 must be a multiple of 4 (an even count of the 4 types)",
    ),
    ("session: [1, 2\n", "bad.yaml:2: <top>: not valid YAML"),
    ("session: !!python/object:os.system {}\n", "bad.yaml:1: session: YAML tag"),
    ("game:\n  show_prediction: 1\n", "bad.yaml:2: game.show_prediction: got 1; expected true or false"),
    # numbers that are not finite, geometry without a direction, a session of no trials (issue 13)
    ("session:\n  time_scale: .nan\n", "bad.yaml:2: session.time_scale: got nan; allowed: a finite number"),
    (
        "session:\n  hang_timeout_s: .inf\n",
        "bad.yaml:2: session.hang_timeout_s: got inf; allowed: a finite number",
    ),
    (
        "session:\n  trial_timeout_s: 1.0e+400\n",
        "bad.yaml:2: session.trial_timeout_s: got inf; allowed: a finite",
    ),
    (
        "session:\n  startup_timeout_s: 1.0e+9\n",
        "bad.yaml:2: session.startup_timeout_s: got 1000000000.0; allowed: > 0",
    ),
    ("robot:\n  tip_m: [0, .nan, 0]\n", "bad.yaml:2: robot.tip_m[1]: got nan; allowed: a finite number"),
    ("session:\n  trials: []\n", "bad.yaml:2: session.trials: got 0 items; allowed: at least 1"),
    (
        "screen:\n  pose:\n    x_axis: [0, 0, 0]\n",
        "bad.yaml:3: screen.pose.x_axis: got [0.0, 0.0, 0.0]: a direction of length 0; allowed: length 1e-6",
    ),
    ("screen:\n  pose:\n    y_axis: [2, 0, 0]\n", "bad.yaml:3: screen.pose: screen axes (1.0, 0.0, 0.0) and"),
    (
        "robot:\n  tracker_orientation_xyzw: [0, 0, 0, 0]\n",
        "bad.yaml:2: robot.tracker_orientation_xyzw: got [0.0, 0.0, 0.0, 0.0]: no rotation;"
        " allowed: a non-zero",
    ),
    (
        "session:\n  trials:\n    - {name: a, seed: 99999999999999999999}\n",
        "bad.yaml:3: session.trials[0].seed: got 99999999999999999999; allowed: an integer from -2**63",
    ),
    (
        "session:\n  trials:\n    - {name: a, seed: !!int x}\n",
        "bad.yaml:3: session.trials[0].seed: got 'x': not a readable int",
    ),
    # endpoints, and TLS exactly with tls/ endpoints
    (
        "bus:\n  listen: tcp/127.0.0.1:70000\n",
        "bad.yaml:2: bus.listen: got 'tcp/127.0.0.1:70000': port '70000' is not 0-65535;"
        " allowed: tcp/<host>:<port>",
    ),
    (
        "bus:\n  listen: zmq/127.0.0.1:7447\n",
        "bad.yaml:2: bus.listen: got 'zmq/127.0.0.1:7447': protocol 'zmq'",
    ),
    (
        "bus:\n  listen: tcp/:7447\n",
        "bad.yaml:2: bus.listen: got 'tcp/:7447': host ':7447' is not an address",
    ),
    ("bus:\n  listen: 7447\n", "bad.yaml:2: bus.listen: got 7447; expected a string"),
    (
        "bus:\n  connect: [tcp/10.0.0.2:0]\n",
        "bad.yaml:2: bus.connect: [0]: got 'tcp/10.0.0.2:0': port '0' is not 1-65535",
    ),
    (
        "bus:\n  listen: tcp/127.0.0.1:0\n  security:\n    tls: {ca: ca.pem, cert: r.pem, key: k.pem}\n",
        "bad.yaml:2: bus.listen: got 'tcp/127.0.0.1:0' with bus.security.tls:"
        " the session would run in plain TCP; allowed: tls/<host>:<port>",
    ),
    (
        "bus:\n  listen: tls/127.0.0.1:0\n",
        "bad.yaml:2: bus.listen: got 'tls/127.0.0.1:0' without bus.security.tls",
    ),
    (
        "bus:\n  listen: tls/h:1\n  connect: [tcp/h:2]\n"
        "  security:\n    tls: {ca: ca.pem, cert: r.pem, key: k.pem}\n",
        "bad.yaml:3: bus.connect[0]: got 'tcp/h:2'; allowed: tls/<host>:<port>, as bus.listen",
    ),
    # YAML that composes to too much, or cannot be composed at all
    ("a: &x 1\nb: *x\nc: &x 2\n", "bad.yaml:3: <top>: anchor &x given twice; allowed: each anchor once"),
    ("session: &s\n  study: *s\n", "bad.yaml:2: <top>: alias *s is inside its own anchor; allowed: an alias"),
    (
        "session: {study: " + "[" * 40 + "]" * 40 + "}\n",
        "bad.yaml:1: <top>: nested 33 levels deep; allowed: at most 32",
    ),
    ('session:\n  study: "a\x00b"\n', "bad.yaml:2: <top>: character U+0000 is not allowed in YAML"),
    ("session: {}\n---\nsession: {}\n", "bad.yaml:2: <top>: more than one document; allowed: one document"),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_bad_configs_name_file_line_key_and_allowed_values(text: str, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_config_text(text, "bad.yaml")
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)


def test_bad_override_names_the_flag() -> None:
    with pytest.raises(ConfigError, match=r"^--set: session.time_scale: got 0.0; allowed: > 0"):
        load_config_text("{}", "x.yaml", ["session.time_scale=0"])


def test_cli_exits_2_and_starts_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("session:\n  participant: P1\n  time_scale: -3\n")
    out = tmp_path / "out"
    assert cli_main(["run", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"blockcopy: config error: {bad}:3: session.time_scale: got -3.0; allowed: > 0 and <= 100"]
    assert not out.exists()
    assert cli_main(["config", "check", str(bad)]) == 2


@pytest.mark.parametrize("name", sorted(p.name for p in (REPO / "configs").glob("*.yaml")))
def test_shipped_configs_are_valid(name: str) -> None:
    load_config(REPO / "configs" / name)


def test_configuration_key_reference_is_current() -> None:
    from runtime.config_docs import render

    doc = (REPO / "docs" / "configuration.md").read_text()
    assert doc.endswith(render()), "regenerate the table: see docs/configuration.md"


def test_the_viewers_address_and_port_are_checked() -> None:
    cfg = load_config_text("roles:\n  viewer: {}\n", "v.yaml")
    assert cfg.roles.viewer is not None and (cfg.roles.viewer.host, cfg.roles.viewer.port) == (
        "127.0.0.1",
        8765,
    )
    assert "viewer" in cfg.roles.enabled()
    with pytest.raises(ConfigError, match=r"v.yaml:3: roles.viewer.host: got 'ws://x': not a host"):
        load_config_text("roles:\n  viewer:\n    host: ws://x\n", "v.yaml")
    with pytest.raises(
        ConfigError, match=r"v.yaml:2: roles.viewer.port: got 70000; allowed: >= 0 and <= 65535"
    ):
        load_config_text("roles:\n  viewer: {port: 70000}\n", "v.yaml")
