"""The Foxglove scene made from a session's messages: what is drawn, in which frame, how often."""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

from mcap.reader import make_reader

from runtime.config import load_config_text
from runtime.keys import SessionKeys
from runtime.messages import (
    Candidate,
    GameEvent,
    GameObject,
    GameState,
    HeldPiece,
    IntentPrediction,
    RigidBodyPose,
    ScreenGaze,
    SessionEvent,
)
from runtime.recording import RecordingWriter
from runtime.scene import (
    SCENE_EVENTS_TOPIC,
    SCENE_INTENT_TOPIC,
    SCENE_LIFETIME_NS,
    SCENE_PERIOD_NS,
    SceneBuilder,
)

MS = 1_000_000
GAME_STATE_KEY, GAZE_KEY, EVENTS_KEY = "bc/S1/game/state", "bc/S1/fusion/gaze", "bc/S1/game/events"


def state(t_ns: int, held: bool = False) -> GameState:
    objects = [
        GameObject(id="stock/0", kind="stock", block_type=0, orientation=1, x_mm=80, y_mm=160, size_mm=65),
        GameObject(
            id="stock/1",
            kind="stock",
            block_type=1,
            orientation=0,
            x_mm=245,
            y_mm=160,
            size_mm=65,
            present=False,
        ),
        GameObject(id="cell/0", kind="cell", block_type=2, orientation=3, x_mm=415, y_mm=133, size_mm=65),
        GameObject(
            id="cell/1",
            kind="cell",
            block_type=3,
            orientation=0,
            x_mm=492,
            y_mm=133,
            size_mm=65,
            complete=True,
        ),
    ]
    return GameState(
        t_ns=t_ns,
        trial=0,
        running=True,
        objects=objects,
        held=HeldPiece(block_type=2, orientation=3, from_id="stock/2") if held else None,
        gripper="closed" if held else "open",
        gripper_progress=1.0,
        tip_x_mm=300.0,
        tip_y_mm=200.0,
        placed=1,
        to_place=19,
    )


def builder() -> SceneBuilder:
    return SceneBuilder.for_config(load_config_text("{}", "<scene>"))


def test_ten_a_second_of_game_time_whatever_the_state_rate() -> None:
    scene = builder()
    made = [t for t in range(0, 2000, 16) if scene.observe(state(t * MS))]
    assert len(made) == 20
    assert all(b - a in (96, 112) for a, b in pairwise(made))


def test_what_the_scene_draws() -> None:
    scene = builder()
    scene.observe(ScreenGaze(t_ns=1, x_mm=100.0, y_mm=120.0, valid=True, on_screen=True))
    scene.observe(
        RigidBodyPose(
            t_ns=1,
            device_t_ns=0,
            frame_number=1,
            body_id=1,
            body_name="robot",
            position_m=(0.1, 1.2, 0.5),
            orientation_xyzw=(0.0, 0.0, 0.0, 1.0),
            mean_error_m=0.0,
            valid=True,
        )
    )
    ((_, update), (_, transforms), _) = scene.observe(state(5 * MS, held=True))
    ids = [e["id"] for e in update["entities"]]
    assert ids == ["screen", "stock/0", "cell/0", "cell/1", "tip", "gaze"]  # the empty slot is not drawn
    by_id = {e["id"]: e for e in update["entities"]}
    assert all(
        e["frame_id"] == "screen" and e["lifetime"]["nsec"] == SCENE_LIFETIME_NS for e in by_id.values()
    )
    assert by_id["cell/0"]["cubes"][0]["color"]["a"] < by_id["cell/1"]["cubes"][0]["color"]["a"]
    assert by_id["stock/0"]["cubes"][0]["pose"]["position"]["x"] == 0.08  # screen metres
    assert len(by_id["tip"]["cubes"]) == 1  # the held piece
    assert update["entities"][0]["timestamp"] == {"sec": 0, "nsec": 5 * MS}
    frames = [(t["parent_frame_id"], t["child_frame_id"]) for t in transforms["transforms"]]
    assert frames == [("world", "screen"), ("world", "robot"), ("robot", "tip")]
    assert transforms["transforms"][1]["translation"] == {"x": 0.1, "y": 1.2, "z": 0.5}
    # a lost gaze is no longer drawn
    scene.observe(ScreenGaze(t_ns=2, x_mm=None, y_mm=None, valid=False, on_screen=False))
    ((_, update), *_) = scene.observe(state(5 * MS + SCENE_PERIOD_NS))
    assert "gaze" not in [e["id"] for e in update["entities"]]


def test_the_plot_and_the_events_that_a_layout_reads() -> None:
    scene = builder()
    assert scene.observe(ScreenGaze(t_ns=1, x_mm=245.0, y_mm=190.0, valid=True, on_screen=True)) == []
    scene.observe(
        IntentPrediction(
            t_ns=2,
            action="pick",
            candidates=[Candidate(id="stock/0", probability=0.25), Candidate(id="stock/1", probability=0.75)],
            predicted_id="stock/1",
            compute_ns=1,
        )
    )
    made = dict(scene.observe(state(5 * MS)))
    intent = made[SCENE_INTENT_TOPIC]
    assert intent["action"] == "pick" and intent["predicted"] == "stock/1"
    assert intent["probability"] == 0.75 and intent["gaze_distance_mm"] == 30.0  # 245,190 to 245,160
    assert intent["pick"] == {"stock_0": 0.25, "stock_1": 0.75} and intent["place"] == {}
    # holding a piece, the place prediction is the one plotted; none yet
    made = dict(scene.observe(state(5 * MS + SCENE_PERIOD_NS, held=True)))
    assert made[SCENE_INTENT_TOPIC]["action"] == "place" and made[SCENE_INTENT_TOPIC]["predicted"] is None
    # events as they happen, the game's and the launcher's
    ((topic, ev),) = scene.observe(GameEvent(t_ns=7, trial=0, kind="pick", object_id="stock/1"))
    assert topic == SCENE_EVENTS_TOPIC and ev == {
        "timestamp": {"sec": 0, "nsec": 7},
        "source": "game",
        "kind": "pick",
        "trial": 0,
        "detail": "stock/1",
    }
    ((_, ev),) = scene.observe(SessionEvent(t_ns=8, kind="annotation", role="experimenter", detail="a: b"))
    assert ev["source"] == "launcher" and ev["kind"] == "annotation" and ev["detail"] == "experimenter a: b"


def test_the_live_copy_is_what_the_recording_holds(tmp_path: Path) -> None:
    """The recorder hands the live view each scene message it writes: the same bytes, the same log
    time, in the same order (``on_scene``)."""
    live: list[tuple[str, bytes, int]] = []
    path = tmp_path / "scene.mcap"
    with RecordingWriter(path, {"study": "scene"}, scene=builder(), on_scene=lambda *m: live.append(m)) as w:
        for i in range(30):
            t = i * 16 * MS
            w.write(GAME_STATE_KEY, state(t, held=i > 15), t + MS)
            w.write(
                GAZE_KEY,
                ScreenGaze(t_ns=t, seq=i, valid=True, on_screen=True, x_mm=300.0, y_mm=200.0),
                t + 2 * MS,
            )
        w.write(EVENTS_KEY, GameEvent(t_ns=500 * MS, trial=0, kind="pick", object_id="stock/0"), 501 * MS)
    with path.open("rb") as f:
        written = [
            (channel.topic, message.data, message.log_time)
            for _, channel, message in make_reader(f).iter_messages(log_time_order=False)
            if channel.topic.startswith("/scene/")
        ]
    assert {topic for topic, _, _ in live} == {
        "/scene/update",
        "/scene/transforms",
        "/scene/intent",
        SCENE_EVENTS_TOPIC,
    }
    assert live == written
    assert all(SessionKeys.scene_topic(SessionKeys("S1").scene(topic)) == topic for topic, _, _ in live)
