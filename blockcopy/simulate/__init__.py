"""Batch simulation: whole simulated studies without zenoh, as fast as the machine allows.

``blockcopy simulate --participants 16 --trials 3 --seed 0 --out DIR`` plays every simulated
participant's session in one process (one process per core, a ``spawn`` pool over participants)
and writes the same recordings a live session of the same config writes: one MCAP file per trial
under ``DIR/<participant>/<session>/<NN>-<trial>.mcap``, the same channels, schemas, metadata keys
(``source`` ``batch``) and message objects.

Like the launcher, this package composes the roles; it passes between them the message objects that
would travel on zenoh, with the live roles' semantics:

- the devices sample on session-time tickers from 0: motion capture at ``roles.optitrack.rate_hz``,
  the eye tracker at ``roles.eyetracker.rate_hz``, the game state at ``game.state_rate_hz``; each
  stream has its own ``seq`` from 0 for the whole session (as a live publisher);
- every message reaches its subscribers :data:`LATENCY_NS` after its ``t_ns``; that is also its
  ``log_time`` in the recording;
- the game is fed fusion's tip (one per pose) and the handle events (at the commands' ``at_ns``)
  that have reached it, in ``t_ns`` order, then steps and publishes its state; the participant
  sees each running state as it arrives and every game event;
- a trial is prepared (its file opened) 1 s into the session or 0.2 s after the previous trial
  ended, started 0.2 s later, and ended 0.2 s after ``trial_complete`` (the launcher's pause).

Device samples are computed by the live backends' device models (``SimulatedMocap``,
``SimulatedEyeTracker``, ``Fusion``), in small vectorised batches: the poses between two game
states (they feed the game), and the gaze of every half second (nothing in a session without a
predictor reads it back). The participant publishes every command at least 30 ms ahead of its
start, so a batch never needs a command that is not yet known.

Its parts: :mod:`~blockcopy.simulate.plan` (who plays which trials, with which seeds),
:mod:`~blockcopy.simulate.channels` (the bus's stand-in: ``seq``, keys, the recording),
:mod:`~blockcopy.simulate.devices` (the device blocks), :mod:`~blockcopy.simulate.session` (one
participant's session), :mod:`~blockcopy.simulate.pool` (many sessions on worker processes) and
:mod:`~blockcopy.simulate.command` (``blockcopy simulate``).

Seeds: participant ``k`` (``S01`` is 1) plays with ``roles.participant.seed = 1000 × seed + k``,
exactly as a live session with that seed; trial ``i``'s game seed is drawn from
``(seed, k, i)``. The same seed gives byte-identical files.
"""

from blockcopy.simulate.channels import LATENCY_NS
from blockcopy.simulate.plan import (
    SimulationError,
    base_config,
    participant_config,
    participant_seed,
    study_trials,
    trial_seed,
)
from blockcopy.simulate.pool import SessionJob, SessionResult, run_session, run_study, study_jobs
from blockcopy.simulate.session import BatchSession, TrialDone

__all__ = [
    "LATENCY_NS",
    "BatchSession",
    "SessionJob",
    "SessionResult",
    "SimulationError",
    "TrialDone",
    "base_config",
    "participant_config",
    "participant_seed",
    "run_session",
    "run_study",
    "study_jobs",
    "study_trials",
    "trial_seed",
]
