"""The assistance policies act on the right candidate, on the right schedule."""

from __future__ import annotations

import dataclasses

import pytest

from assist.policy import AssistPolicy
from runtime.config import AssistSection, SessionConfig, load_config_text
from runtime.messages import Candidate, GameObject, GameState, HeldPiece, IntentPrediction

MS = 1_000_000


def config(policy: str, threshold: float = 0.5, dwell_s: float = 0.2) -> SessionConfig:
    base = load_config_text("{}", "<test>")
    section = AssistSection(policy=policy, threshold=threshold, dwell_s=dwell_s)  # type: ignore[arg-type]
    return dataclasses.replace(base, robot=dataclasses.replace(base.robot, assist=section))


def stock(i: int, present: bool = True) -> GameObject:
    return GameObject(
        id=f"stock/{i}",
        kind="stock",
        block_type=i,
        orientation=0,
        x_mm=80.0 + 165 * i,
        y_mm=160.0,
        size_mm=65.0,
        present=present,
    )


def state(
    t_ns: int, held: bool = False, placed: int = 0, present: tuple[bool, ...] = (True,) * 4
) -> GameState:
    return GameState(
        t_ns=t_ns,
        trial=0,
        running=True,
        objects=[stock(i, p) for i, p in enumerate(present)],
        held=HeldPiece(block_type=0, orientation=0, from_id="stock/0") if held else None,
        gripper="closed" if held else "open",
        gripper_progress=0.0,
        tip_x_mm=None,
        tip_y_mm=None,
        placed=placed,
        to_place=19,
    )


def prediction(t_ns: int, probabilities: dict[str, float], action: str = "pick") -> IntentPrediction:
    top = max(probabilities, key=probabilities.__getitem__)
    return IntentPrediction(
        t_ns=t_ns,
        action=action,  # type: ignore[arg-type]
        candidates=[Candidate(id=k, probability=v) for k, v in probabilities.items()],
        predicted_id=top,
        compute_ns=0,
    )


P = {"stock/0": 0.1, "stock/1": 0.7, "stock/2": 0.15, "stock/3": 0.05}


def feed(policy: AssistPolicy, probabilities: dict[str, float], times_ms: range) -> list:
    policy.on_state(state(0))
    out = []
    for t in times_ms:
        c = policy.on_prediction(prediction(t * MS, probabilities))
        if c is not None:
            out.append(c)
    return out


@pytest.mark.parametrize(
    ("name", "expected"), [("obey", {"stock/1"}), ("rebel", {"stock/2"}), ("off", set())]
)
def test_each_policy_goes_for_its_candidate(name: str, expected: set[str]) -> None:
    commands = feed(AssistPolicy(config(name)), P, range(0, 1000, 13))
    assert {c.target_id for c in commands} == expected
    assert len(commands) == len(expected)  # once per confident streak, not at every sample
    for c in commands:
        assert c.predicted_id == "stock/1" and c.probability == pytest.approx(0.7)
        assert c.target_probability == pytest.approx(P[c.target_id])
        assert (c.target_x_mm, c.target_y_mm) == (stock(int(c.target_id[-1])).x_mm, 160.0)
        assert c.reason == "confident" and c.policy == name


def test_random_goes_for_valid_candidates_on_the_obedient_schedule() -> None:
    targets = set()
    for seed in range(40):
        section = dataclasses.replace(config("random").robot.assist, seed=seed)  # type: ignore[type-var]
        cfg = dataclasses.replace(
            config("random"), robot=dataclasses.replace(config("random").robot, assist=section)
        )
        commands = feed(AssistPolicy(cfg), P, range(0, 1000, 13))
        obey = feed(AssistPolicy(config("obey")), P, range(0, 1000, 13))
        assert [c.t_ns for c in commands] == [c.t_ns for c in obey]
        targets |= {c.target_id for c in commands}
    assert targets == set(P)


def test_it_waits_for_the_threshold_and_the_dwell() -> None:
    low = {"stock/0": 0.3, "stock/1": 0.45, "stock/2": 0.15, "stock/3": 0.1}
    assert feed(AssistPolicy(config("obey")), low, range(0, 2000, 13)) == []
    commands = feed(AssistPolicy(config("obey", dwell_s=0.5)), P, range(0, 2000, 13))
    assert [c.t_ns for c in commands] == [507 * MS]  # the first sample 0.5 s into the streak


def test_a_changed_mind_restarts_the_dwell() -> None:
    policy = AssistPolicy(config("obey", dwell_s=0.2))
    policy.on_state(state(0))
    other = {"stock/0": 0.7, "stock/1": 0.1, "stock/2": 0.1, "stock/3": 0.1}
    for t in range(0, 150, 10):
        assert policy.on_prediction(prediction(t * MS, P)) is None
    for t in range(150, 340, 10):
        assert policy.on_prediction(prediction(t * MS, other)) is None
    command = policy.on_prediction(prediction(350 * MS, other))
    assert command is not None and command.target_id == "stock/0"


def test_the_robot_goes_back_to_neutral_once_the_person_acts() -> None:
    policy = AssistPolicy(config("obey"))
    (_command,) = feed(policy, P, range(0, 500, 13))
    assert policy.on_state(state(600 * MS)) is None  # nothing changed yet
    neutral = policy.on_state(state(700 * MS, held=True, present=(True, False, True, True)))
    assert neutral is not None and neutral.target_id is None and neutral.reason == "acted"
    # a pick prediction made before the pick is ignored once the state shows the piece held
    assert policy.on_prediction(prediction(710 * MS, P)) is None


def test_a_target_that_is_gone_sends_it_back() -> None:
    policy = AssistPolicy(config("rebel"))
    (command,) = feed(policy, P, range(0, 500, 13))
    assert command.target_id == "stock/2"
    neutral = policy.on_state(state(600 * MS, present=(True, True, False, True)))
    assert neutral is not None and neutral.reason == "target_gone"
