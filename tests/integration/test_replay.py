"""`blockcopy replay` end to end: record a short simulated trial, replay it at two speeds as real
sessions, and compare the replays' recordings with the original, sample by sample.

The device streams must come back exactly: the same samples with the same values, at the same
times relative to the trial's start, marked replayed. What the game and fusion compute from them
must come back too, since they see the same inputs."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import msgspec
import pytest

from devices.fusion import POSE_LAG_NS
from runtime.messages import GameEvent, Message, ScreenGaze, TipPosition
from runtime.recording import RecordedMessage, read_messages, read_metadata

REPO = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]

#: A short trial: 2 × 4 cells of which 4 are placed (about 40 s of session time). The replays
#: inherit the generous hang timeout: this test shares a 2-core machine with other sessions.
SHORT_TRIAL = ["game.rows=2", "game.cols=4", "game.pre_completed=4", "session.hang_timeout_s=10"]
SPEEDS = (20.0, 1.0)
DEVICE_STREAMS = ("optitrack/pose", "eyetracker/gaze", "handle/events")
#: Until fusion and the game combine their inputs by t_ns (not by arrival order), what they compute
#: from the same inputs depends on the processes' latencies. Remove once they do.


def run(args: list[str], timeout_s: float = 90) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, timeout=timeout_s, env=env, cwd=REPO
    )


@dataclass(frozen=True)
class Trial:
    """One recording, its messages by stream (``role/stream``), and its trial's start."""

    path: Path
    streams: dict[str, list[Message]]
    start_ns: int

    @classmethod
    def load(cls, path: Path) -> Trial:
        streams: dict[str, list[Message]] = {}
        records: list[RecordedMessage] = list(read_messages(path))
        for rec in records:
            streams.setdefault(rec.key.split("/", 2)[2], []).append(rec.message)
        start = next(
            m for m in streams["game/events"] if isinstance(m, GameEvent) and m.kind == "trial_start"
        )
        return cls(path, streams, start.t_ns)

    def relative(self, stream: str) -> dict[int, Message]:
        """The stream's messages by ``t_ns`` relative to the trial's start."""
        return {m.t_ns - self.start_ns: m for m in self.streams.get(stream, [])}

    def game_events(self) -> list[tuple[int, str, str | None, int | None]]:
        return [
            (m.t_ns - self.start_ns, m.kind, m.object_id, m.orientation)
            for m in self.streams["game/events"]
            if isinstance(m, GameEvent)
        ]


def comparable(msg: Message) -> dict[str, object]:
    """A message's fields without those a replay renumbers or marks."""
    fields = msgspec.structs.asdict(msg)
    for name in ("t_ns", "seq", "replayed"):
        fields.pop(name, None)
    return fields


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[float | str, Trial]]:
    out = tmp_path_factory.mktemp("replay")
    sets = [a for s in SHORT_TRIAL for a in ("--set", s)]
    original = run(
        ["-m", "blockcopy.cli", "run", "configs/ci.yaml", "--out", str(out / "A"), "--no-view", *sets]
    )
    assert original.returncode == 0, original.stderr[-3000:]
    (source,) = (out / "A").rglob("*.mcap")
    trials: dict[float | str, Trial] = {"original": Trial.load(source)}
    # A replay takes the recording's length at its speed; a loaded machine makes the original
    # trial longer (in session time), so the limit follows what this one took, plus start-up.
    length_s = (max(r.log_time_ns for r in read_messages(source)) - trials["original"].start_ns) / 1e9
    for speed in SPEEDS:
        script = (
            "import sys; from pathlib import Path; from blockcopy.replay import replay_main; "
            f"sys.exit(replay_main(Path({str(source)!r}), {speed}, 'replay{int(speed)}', "
            f"out_dir=Path({str(out / 'B')!r})))"
        )
        replay = run(["-c", script], timeout_s=90 + length_s / speed)
        assert replay.returncode == 0, (replay.stdout + replay.stderr)[-3000:]
        (path,) = (out / "B").glob(f"*/replay{int(speed)}/*.mcap")
        trials[speed] = Trial.load(path)
    yield trials


@pytest.mark.parametrize("speed", SPEEDS)
@pytest.mark.parametrize("stream", DEVICE_STREAMS)
def test_device_samples_come_back_exactly(
    recordings: dict[float | str, Trial], speed: float, stream: str
) -> None:
    original, replay = recordings["original"], recordings[speed]
    want, got = original.relative(stream), replay.relative(stream)
    assert len(want) > 0
    assert sorted(got) == sorted(want)  # the same times relative to the trial's start, exactly
    for t, msg in got.items():
        assert comparable(msg) == comparable(want[t]), (stream, t)
        assert getattr(msg, "replayed", None) is True
    seqs = [m.seq for m in replay.streams[stream]]
    assert seqs == list(range(len(seqs)))  # renumbered from 0, no gaps


@pytest.mark.parametrize("speed", SPEEDS)
def test_the_replay_session_says_what_it_is(recordings: dict[float | str, Trial], speed: float) -> None:
    original, replay = recordings["original"], recordings[speed]
    meta, source = (
        read_metadata(replay.path)["blockcopy.session"],
        read_metadata(original.path)["blockcopy.session"],
    )
    assert float(meta["time_scale"]) == speed
    assert (meta["seed"], meta["trial_name"]) == (source["seed"], source["trial_name"])
    config = msgspec.json.decode(meta["config"])
    assert config["roles"].get("participant") is None
    for role in ("optitrack", "eyetracker", "handle"):
        assert config["roles"][role]["backend"] == "replay"
        assert config["roles"][role]["replay"]["file"] == str(original.path.resolve())


@pytest.mark.parametrize("speed", SPEEDS)
def test_the_game_plays_the_same_trial(recordings: dict[float | str, Trial], speed: float) -> None:
    original, replay = recordings["original"], recordings[speed]
    events = replay.game_events()
    assert [e[1] for e in events].count("place") == 4
    assert events == original.game_events()


@pytest.mark.parametrize("speed", SPEEDS)
@pytest.mark.parametrize("stream", ["fusion/tip", "fusion/gaze"])
def test_fusion_computes_the_same_points(
    recordings: dict[float | str, Trial], speed: float, stream: str
) -> None:
    """One fused sample per replayed device sample, equal to the original's at the same time.

    The original has a few more, fused from device samples taken before its recorder opened the
    file; gaze samples from before the first recorded pose (plus fusion's pose lag) were fused with
    such unrecorded poses, so they are not compared."""
    original, replay = recordings["original"], recordings[speed]
    want, got = original.relative(stream), replay.relative(stream)
    poses = original.relative("optitrack/pose")
    device = original.relative("optitrack/pose" if stream == "fusion/tip" else "eyetracker/gaze")
    assert set(got) == set(device)
    differ = []
    for t, msg in got.items():
        if t < min(poses) + POSE_LAG_NS:  # fused with a pose from before the recording began
            continue
        assert isinstance(msg, TipPosition | ScreenGaze)
        ref = want.get(t)
        if ref is None:
            continue
        assert isinstance(ref, TipPosition | ScreenGaze)
        same = msg.valid == ref.valid and (
            not msg.valid or math.dist((msg.x_mm or 0, msg.y_mm or 0), (ref.x_mm or 0, ref.y_mm or 0)) < 1e-6
        )
        if not same:
            differ.append(t)
    assert not differ, f"{len(differ)} of {len(got)} differ, first at {min(differ) / 1e9:.3f} s"
