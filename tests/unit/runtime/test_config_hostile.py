"""Config files made to hang or crash the loader: `blockcopy config check` refuses each in under a
second with exit 2 and one line naming the file, line and key; every float key refuses NaN and
infinity; the security files a config names are checked on the host that runs the session.

Times are this process's CPU time: the bound is on the work a file can cause, not on how busy the
shared test machine is."""

from __future__ import annotations

import dataclasses
import math
import time
import typing
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from blockcopy.cli import main as cli_main
from runtime.config import MAX_CONFIG_BYTES, ROLE_NAMES, SessionConfig, load_config, load_config_text
from runtime.schema import ConfigError


def bomb(levels: int, fan: int) -> str:
    """The "billion laughs": each level an anchored list of ``fan`` aliases of the level before."""
    lines = [f"l0: &l0 [{', '.join(['lol'] * fan)}]"]
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * fan)}]" for i in range(1, levels)]
    return "\n".join(lines) + "\n"


HOSTILE: dict[str, tuple[bytes, str]] = {
    "alias bomb": (bomb(9, 9).encode(), ":5: <top>: expands to more than 10000 values"),
    "recursive alias": (b"session: &s\n  study: *s\n", ":2: <top>: alias *s is inside its own anchor"),
    "self-containing list": (b"a: &a [*a]\n", ":1: <top>: alias *a is inside its own anchor"),
    "20,000 levels of flow lists": (b"a: " + b"[" * 20000 + b"]" * 20000, ":1: <top>: "),
    "20,000 levels of block lists": (b"- " * 20000 + b"x\n", ":1: <top>: nested 33 levels deep"),
    "20,000 levels of mappings": (b"a: {" * 20000 + b"}" * 20000, ":1: <top>: "),
    "Latin-1 byte in a comment": (b"# caf\xe9\nsession: {}\n", ":1: <top>: byte 0xe9 is not UTF-8 text"),
    "Latin-1 byte in a value": (b"session:\n  study: caf\xe9\n", ":2: <top>: byte 0xe9 is not UTF-8 text"),
    "NUL byte": (b"session:\n  study: a\x00\n", ":2: <top>: character U+0000 is not allowed"),
    "over the size limit": (b"#" * (MAX_CONFIG_BYTES + 1), ": <top>: more than 1048576 bytes"),
    "5,000-digit integer": (b"session: {time_scale: " + b"9" * 5000 + b"}\n", ":1: session.time_scale: got"),
    "NaN time scale": (
        b"session:\n  time_scale: .nan\n",
        ":2: session.time_scale: got nan; allowed: a finite",
    ),
    "no trials": (b"session:\n  trials: []\n", ":2: session.trials: got 0 items; allowed: at least 1"),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_config_check_refuses_in_a_second_with_one_line(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    content, message = HOSTILE[name]
    path = tmp_path / "hostile.yaml"
    path.write_bytes(content)
    t0 = time.process_time()
    status = cli_main(["config", "check", str(path)])
    elapsed = time.process_time() - t0
    err = capsys.readouterr().err.splitlines()
    assert status == 2
    assert elapsed < 1.0, f"{name}: {elapsed:.2f} s"
    assert len(err) == 1 and err[0].startswith(f"blockcopy: config error: {path}{message}"), err
    assert "; allowed: " in err[0]


def float_keys(cls: typing.Any = SessionConfig, prefix: str = "") -> list[tuple[str, int | None]]:
    """Every float in the config schema: (key path, index within a tuple or ``None``)."""
    found: list[tuple[str, int | None]] = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp, key = hints[f.name], f"{prefix}{f.name}"
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        inner = next((a for a in [tp, *args] if dataclasses.is_dataclass(a)), None)
        if inner is not None:
            found += float_keys(inner, key + ".")
        elif typing.get_origin(tp) is tuple:
            found += [(key, i) for i, a in enumerate(typing.get_args(tp)) if a is float]
        elif tp is float or float in args:
            found.append((key, None))
    return found


FLOAT_KEYS = [k for k in float_keys() if not k[0].startswith("session.trials")]


def with_value(key: str, index: int | None, value: float) -> dict[str, typing.Any]:
    """The default config with every role, as plain values, with ``value`` at ``key``."""
    roles = ", ".join(f"{name}: {{}}" for name in ROLE_NAMES)
    plain = load_config_text(f"roles: {{{roles}}}", "x").to_plain()
    *parents, last = key.split(".")
    node = plain
    for part in parents:
        node = node.setdefault(part, {})  # an optional section left out of the defaults
    if index is None:
        node[last] = value
    else:
        node[last] = [*node[last][:index], value, *node[last][index + 1 :]]
    return plain


def test_float_keys_are_found() -> None:
    keys = {k for k, _ in FLOAT_KEYS}
    assert {
        "session.time_scale",
        "session.duration_s",
        "screen.pose.x_axis",
        "roles.predictor.backoff_s",
    } <= keys
    assert len(FLOAT_KEYS) > 30


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize(
    ("key", "index"), FLOAT_KEYS, ids=[f"{k}[{i}]" if i is not None else k for k, i in FLOAT_KEYS]
)
def test_every_float_key_refuses_nan_and_infinity(key: str, index: int | None, value: float) -> None:
    text = yaml.safe_dump(with_value(key, index, value))
    with pytest.raises(ConfigError) as info:
        load_config_text(text, "f.yaml")
    where = f"{key}[{index}]" if index is not None else key
    assert info.value.path == where
    assert info.value.problem == f"got {value!r}; allowed: a finite number"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(content=st.binary(max_size=2048))
def test_random_bytes_give_a_config_or_one_line_in_a_second(
    content: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "random.yaml"
    path.write_bytes(content)
    t0 = time.process_time()
    status = cli_main(["config", "check", str(path)])
    assert time.process_time() - t0 < 1.0
    err = capsys.readouterr().err.splitlines()
    assert (status, err) == (0, []) or (status == 2 and len(err) == 1 and str(path) in err[0])


#: YAML pieces that nest, anchor and alias: the strategy below strings them into documents.
PIECES = [
    "[",
    "]",
    "{",
    "}",
    "- ",
    "\n",
    "  ",
    "a: ",
    "b: ",
    ", ",
    "&x ",
    "&y ",
    "*x",
    "*y",
    "1",
    ".nan",
    "~",
]


@settings(max_examples=300, deadline=None)
@given(parts=st.lists(st.sampled_from(PIECES), max_size=400), repeat=st.integers(1, 200))
def test_nesting_and_aliases_give_a_config_or_a_config_error_in_a_second(
    parts: list[str], repeat: int
) -> None:
    text = "".join(parts) * repeat
    t0 = time.process_time()
    try:
        load_config_text(text, "fuzz.yaml")
    except ConfigError as err:
        assert "\n" not in str(err) and str(err).startswith("fuzz.yaml")
    assert time.process_time() - t0 < 1.0


@settings(max_examples=100, deadline=None)
@given(levels=st.integers(1, 12), fan=st.integers(1, 12))
def test_alias_expansion_is_bounded(levels: int, fan: int) -> None:
    sizes = [1 + fan]  # a level: its list and what the list holds, aliases expanded
    for _ in range(1, levels):
        sizes.append(1 + fan * sizes[-1])
    expanded = 1 + sum(1 + size for size in sizes)  # the top mapping, each level's key and value
    t0 = time.process_time()
    with pytest.raises(ConfigError) as info:
        load_config_text(bomb(levels, fan), "bomb.yaml")
    assert time.process_time() - t0 < 1.0
    if expanded > 10_000:
        assert "expands to more than 10000 values" in str(info.value)
    else:  # small enough to expand: refused for what it is, an unknown section
        assert str(info.value).startswith("bomb.yaml:1: l0: unknown key")


# --- the security files, on the host that runs the session -------------------------------------------

PEM_CERT = "-----BEGIN CERTIFICATE-----\nMIIB\n-----END CERTIFICATE-----\n"
PEM_KEY = "-----BEGIN PRIVATE KEY-----\nMIIE\n-----END PRIVATE KEY-----\n"
LOCAL = ("launcher", "recorder", "optitrack")


def secured(d: Path) -> Path:
    """A secured config of two local roles and one remote, with every file it names."""
    (d / "ca.pem").write_text(PEM_CERT)
    (d / "router.pem").write_text(PEM_CERT)
    (d / "router-key.pem").write_text(PEM_KEY)
    (d / "creds").mkdir()
    (d / "users.txt").write_text("".join(f"{r}:pw-{r}\n" for r in (*LOCAL, "eyetracker")))
    for role in LOCAL:
        (d / "creds" / f"{role}.cred").write_text(f"{role}:pw-{role}\n")
    path = d / "secure.yaml"
    path.write_text(
        f"""bus:
  listen: tls/127.0.0.1:7447
  security:
    tls:
      ca: {d}/ca.pem
      cert: {d}/router.pem
      key: {d}/router-key.pem
    auth:
      credentials_dir: {d}/creds
      dictionary_file: {d}/users.txt
    acl: true
roles:
  recorder:
  optitrack:
  eyetracker: {{launch: remote}}
"""
    )
    return path


def test_a_secured_config_with_its_files_loads(tmp_path: Path) -> None:
    config = load_config(secured(tmp_path))  # no eyetracker.cred here: that role runs on another PC
    assert config.bus.security is not None and config.bus.security.acl


SPOILED: dict[str, tuple[str, str]] = {
    "no CA": ("ca.pem", ":5: bus.security.tls.ca: got '{d}/ca.pem': cannot read (No such file or directory)"),
    "no certificate": ("router.pem", ":6: bus.security.tls.cert: got '{d}/router.pem': cannot read"),
    "no key": ("router-key.pem", ":7: bus.security.tls.key: got '{d}/router-key.pem': cannot read"),
    "no user list": ("users.txt", ":10: bus.security.auth.dictionary_file: got '{d}/users.txt': cannot read"),
    "no credentials": ("creds", ":9: bus.security.auth.credentials_dir: got '{d}/creds': not a directory"),
    "no recorder.cred": (
        "creds/recorder.cred",
        ":9: bus.security.auth.credentials_dir: {d}/creds/recorder.cred:",
    ),
    "no launcher.cred": (
        "creds/launcher.cred",
        ":9: bus.security.auth.credentials_dir: {d}/creds/launcher.cred:",
    ),
}


@pytest.mark.parametrize("case", sorted(SPOILED))
def test_a_missing_security_file_is_a_config_error(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = secured(tmp_path)
    name, message = SPOILED[case]
    target = tmp_path / name
    if target.is_dir():
        for f in target.iterdir():
            f.unlink()
        target.rmdir()
    else:
        target.unlink()
    assert cli_main(["config", "check", str(path)]) == 2
    (err,) = capsys.readouterr().err.splitlines()
    assert err.startswith(f"blockcopy: config error: {path}{message.format(d=tmp_path)}"), err


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        (
            "ca.pem",
            "not a certificate",
            ":5: bus.security.tls.ca: got '{d}/ca.pem': no PEM CERTIFICATE in it",
        ),
        (
            "router-key.pem",
            PEM_CERT,
            ":7: bus.security.tls.key: got '{d}/router-key.pem': no PEM PRIVATE KEY",
        ),
        (
            "users.txt",
            "launcher\n",
            ":10: bus.security.auth.dictionary_file: got '{d}/users.txt': line 1 is not",
        ),
        (
            "creds/optitrack.cred",
            "game:pw\n",
            ":9: bus.security.auth.credentials_dir: optitrack.cred: user 'game'",
        ),
        (
            "creds/recorder.cred",
            "recorder\n",
            ":9: bus.security.auth.credentials_dir: {d}/creds/recorder.cred: expected",
        ),
    ],
    ids=["CA not PEM", "key not a key", "user list line", "another role's user", "credentials line"],
)
def test_a_malformed_security_file_is_a_config_error(
    name: str, content: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = secured(tmp_path)
    (tmp_path / name).write_text(content)
    assert cli_main(["config", "check", str(path)]) == 2
    (err,) = capsys.readouterr().err.splitlines()
    assert err.startswith(f"blockcopy: config error: {path}{message.format(d=tmp_path)}"), err


def test_tls_with_a_tcp_endpoint_is_refused_by_config_check(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = secured(tmp_path)
    path.write_text(path.read_text().replace("tls/127.0.0.1:7447", "tcp/127.0.0.1:7447"))
    assert cli_main(["config", "check", str(path)]) == 2
    (err,) = capsys.readouterr().err.splitlines()
    assert err == (
        f"blockcopy: config error: {path}:2: bus.listen: got 'tcp/127.0.0.1:7447' with bus.security.tls:"
        " the session would run in plain TCP; allowed: tls/<host>:<port>"
    )
