"""What a batch-simulated study plays: its participants, their seeds and trials, and the check
that a config can be simulated in batch.

Seeds: participant ``k`` (``S01`` is 1) plays with ``roles.participant.seed = 1000 × seed + k``,
exactly as a live session with that seed; trial ``i``'s game seed is drawn from ``(seed, k, i)``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from runtime.config import (
    ASSIST_POLICIES,
    AssistSection,
    PlainRole,
    PredictorRole,
    SessionConfig,
    TrialConfig,
    load_config,
    load_config_text,
    with_design_trials,
)

PARTICIPANT_SEED_STRIDE = 1000


class SimulationError(Exception):
    """A batch simulation that cannot run: the message says what to change."""


def participant_id(index: int) -> str:
    """``S01`` for participant 1."""
    return f"S{index:02d}"


def participant_seed(seed: int, index: int) -> int:
    """``roles.participant.seed`` of participant ``index`` (from 1) in a study of ``seed``."""
    return PARTICIPANT_SEED_STRIDE * seed + index


def trial_seed(seed: int, participant: int, trial: int) -> int:
    """The game seed of trial ``trial`` (from 0) of participant ``participant`` (from 1)."""
    return int(np.random.SeedSequence([seed, participant, trial]).generate_state(1)[0])


def study_trials(seed: int, participant: int, trials: int, practice: bool) -> list[TrialConfig]:
    """``trial1..trialN``, after a ``practice`` trial when asked."""
    names = (["practice"] if practice else []) + [f"trial{i + 1}" for i in range(trials)]
    return [
        TrialConfig(name, trial_seed(seed, participant, i), practice=practice and i == 0)
        for i, name in enumerate(names)
    ]


def participant_config(
    base: SessionConfig, index: int, seed: int, trials: int, practice: bool
) -> SessionConfig:
    """The resolved config of participant ``index``'s session (what its recordings carry); with a
    study design, its trials are the design's, in participant ``index``'s condition order."""
    who = participant_id(index)
    session = replace(
        base.session,
        participant=who,
        session_id=f"{who}-batch-seed{seed}",
        trials=study_trials(seed, index, trials, practice),
    )
    if base.design is not None:
        session = replace(session, trials=with_design_trials(base, index - 1).session.trials)
    assert base.roles.participant is not None
    person = replace(base.roles.participant, seed=participant_seed(seed, index))
    return replace(base, session=session, roles=replace(base.roles, participant=person))


def check_config(config: SessionConfig) -> None:
    """Raise :class:`SimulationError` unless every role of ``config`` can be simulated in batch."""
    r = config.roles
    missing = [
        n
        for n in ("game", "optitrack", "eyetracker", "handle", "fusion", "participant")
        if getattr(r, n) is None
    ]
    if missing:
        raise SimulationError(f"{config.source}: roles {missing} are needed for a batch simulation")
    assert r.optitrack is not None and r.eyetracker is not None and r.handle is not None
    backends = {
        "optitrack": r.optitrack.backend,
        "eyetracker": r.eyetracker.backend,
        "handle": r.handle.backend,
    }
    wrong = {k: v for k, v in backends.items() if v != "simulated"}
    if wrong:
        raise SimulationError(f"{config.source}: backends {wrong}: a batch simulation needs 'simulated'")
    if r.optitrack.transport != "direct":
        raise SimulationError(
            f"{config.source}: roles.optitrack.transport {r.optitrack.transport!r}: needs 'direct'"
        )
    if r.predictor is not None and not config.assisted:
        raise SimulationError(
            f"{config.source}: roles.predictor runs in a batch simulation only with assistance "
            "(robot.assist); remove it"
        )


def with_assistance(base: SessionConfig, policy: str | None) -> SessionConfig:
    """``base`` with every trial under ``policy`` (``None``: as the config says). A policy other
    than ``off`` adds the predictor (``model: auto`` unless one is set) and the assistance role;
    ``off`` leaves the config as it is, so its recordings are those of a session without assistance."""
    if policy is None or (policy == "off" and not base.assisted):
        return base
    if policy not in ASSIST_POLICIES:
        raise SimulationError(f"--assist {policy!r}: allowed: {', '.join(ASSIST_POLICIES)}")
    section = replace(base.robot.assist or AssistSection(), policy=policy)  # type: ignore[arg-type]
    roles = replace(base.roles, predictor=base.roles.predictor or PredictorRole(), assist=PlainRole())
    trials = [replace(t, condition=None) for t in base.session.trials]
    return replace(
        base,
        robot=replace(base.robot, assist=section),
        roles=roles,
        design=None,
        session=replace(base.session, trials=trials),
    )


def without_assistance(config: SessionConfig) -> SessionConfig:
    """``config`` as a session without the robot's assistance, predictor or design."""
    trials = [replace(t, condition=None) for t in config.session.trials]
    return replace(
        config,
        robot=replace(config.robot, assist=None),
        roles=replace(config.roles, predictor=None, assist=None),
        design=None,
        session=replace(config.session, trials=trials),
    )


def base_config(path: Path | None) -> SessionConfig:
    """The study's config: ``path``, or the defaults."""
    return load_config(path) if path is not None else load_config_text("{}", "<defaults>")
