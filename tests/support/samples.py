"""A valid example of every wire message, for tests."""

from __future__ import annotations

from runtime import messages as m

SAMPLES: list[m.Message] = [
    m.RigidBodyPose(
        t_ns=5,
        device_t_ns=7,
        frame_number=1,
        body_id=2,
        body_name="robot",
        position_m=(0.1, 0.2, 0.3),
        orientation_xyzw=(0.0, 0.0, 0.0, 1.0),
        mean_error_m=0.001,
        valid=True,
        latency_ns=5_500_000,
    ),
    m.GazeRay(t_ns=1, device_t_ns=2, origin_mm=None, direction=None, valid=False),
    m.GazeRay(
        t_ns=1,
        device_t_ns=2,
        origin_mm=(1.0, 2.0, 600.0),
        direction=(0.0, 0.0, -1.0),
        valid=True,
        pupil_mm=3.2,
    ),
    m.HandleEvent(t_ns=1, device_t_ns=1, kind="rotate"),
    m.ScreenGaze(t_ns=3, x_mm=10.0, y_mm=20.0, valid=True, on_screen=True, eye_distance_mm=640.0),
    m.TipPosition(t_ns=3, x_mm=1.0, y_mm=2.0, z_mm=3.0, valid=True),
    m.GameState(
        t_ns=9,
        trial=1,
        running=True,
        objects=[
            m.GameObject(
                id="cell/0", kind="cell", block_type=1, orientation=3, x_mm=1.0, y_mm=2.0, size_mm=65.0
            )
        ],
        held=m.HeldPiece(block_type=1, orientation=2, from_id="stock/1"),
        gripper="closed",
        gripper_progress=1.0,
        tip_x_mm=None,
        tip_y_mm=None,
        placed=3,
        to_place=19,
    ),
    m.GameEvent(t_ns=4, trial=0, kind="pick", object_id="stock/2", handle_seq=9),
    m.PointerSample(t_ns=2, x_mm=10.0, y_mm=None, buttons=1, keys=("r", "space")),
    m.GazeSegment(t_ns=1, start_ns=2, end_ns=3, from_mm=(0.0, 0.0), to_mm=(1.0, 1.0)),
    m.TipSegment(t_ns=1, start_ns=2, end_ns=3, from_mm=(0.0, 0.0, 1.0), to_mm=(1.0, 1.0, 1.0)),
    m.HandleCommand(t_ns=1, at_ns=5, kind="trigger_down"),
    m.IntentPrediction(
        t_ns=1,
        action="pick",
        candidates=[m.Candidate(id="stock/0", probability=0.7)],
        predicted_id="stock/0",
        compute_ns=1000,
    ),
    m.AssistCommand(
        t_ns=1,
        trial=0,
        action="place",
        policy="rebel",
        target_id="cell/3",
        target_x_mm=400.0,
        target_y_mm=200.0,
        predicted_id="cell/4",
        probability=0.8,
        target_probability=0.1,
        gaze_t_ns=1,
        reason="confident",
    ),
    m.AssistResponse(
        t_ns=1, trial=0, kind="correction", target_id="cell/4", error_mm=40.0, start_ns=2, end_ns=3
    ),
    m.RobotTip(
        t_ns=1,
        hand_x_mm=10.0,
        hand_y_mm=20.0,
        offset_x_mm=5.0,
        offset_y_mm=-5.0,
        x_mm=15.0,
        y_mm=15.0,
        goal_id="cell/3",
        command_seq=0,
        command_t_ns=1,
        received_ns=1,
    ),
    m.SessionEvent(t_ns=1, kind="role_restarted", role="game", exit_code=-9, restarts=1),
    m.ClockOffset(t_ns=1, role="game", host="h", offset_ns=-5, previous_offset_ns=0, rtt_ns=7, keys=["k"]),
    m.RoleStatus(t_ns=1, role="game", pid=3, state="ready", counters={"a": 1}),
    m.SessionControl(t_ns=1, command="start_trial", trial=2, trial_name="t", seed=4),
    m.ExperimenterRequest(t_ns=0, command="annotate", text="a note", client="me@lab"),
    m.ExperimenterReply(t_ns=0, accepted=True, detail="recorded", trial=1, paused=False),
]


def sample_message(cls: type[m.Message]) -> m.Message:
    return next(s for s in SAMPLES if type(s) is cls)
