"""The handheld robot's actuated tip: where the game sees the tip when the robot can move it.

The hand holds the robot's handle; motion capture gives where the hand puts the tip. An assisted
robot moves its tip relative to the handle, within a disc of ``reach_mm``, at most ``speed_mm_s``,
``latency_ms`` after a command reaches it, towards the command's target. The game picks and
places with the effective tip, hand plus offset.

The person always stays in charge: the robot goes for a target only once the hand has brought it
within reach, and when the hand then takes it out of reach again (the person resisting), it
*yields*: the tip returns to where the hand holds it, and stays there until the next command.
Everything here runs on session time, from the tip samples' ``t_ns``, so the same inputs give the
same effective tips live and in the batch simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from runtime.config import AssistSection
from runtime.messages import AssistCommand, RobotTip, TipPosition

MS = 1_000_000


@dataclass(frozen=True)
class ActuatorParams:
    reach_mm: float
    speed_mm_s: float
    latency_ns: int

    @classmethod
    def from_config(cls, section: AssistSection) -> ActuatorParams:
        return cls(section.reach_mm, section.speed_mm_s, round(section.latency_ms * MS))


@dataclass
class _Goal:
    command: AssistCommand
    received_ns: int
    x_mm: float
    y_mm: float
    engaged: bool = False  # the hand has brought the goal within reach
    yielded: bool = False


class Actuator:
    """The tip's offset from the hand, moved towards the commanded goal at every tip sample."""

    def __init__(self, params: ActuatorParams) -> None:
        self.params = params
        self.offset = (0.0, 0.0)
        self._goal: _Goal | None = None
        self._last_ns: int | None = None

    def reset(self) -> None:
        """Back to neutral, no command (a new trial)."""
        self.offset, self._goal, self._last_ns = (0.0, 0.0), None, None

    def command(self, command: AssistCommand, received_ns: int) -> None:
        """Follow ``command`` from ``latency`` after its ``t_ns`` (a target of ``None``: neutral)."""
        if command.target_id is None or command.target_x_mm is None or command.target_y_mm is None:
            self._goal = None
            return
        self._goal = _Goal(command, received_ns, command.target_x_mm, command.target_y_mm)

    def _desired(self, hand_x: float, hand_y: float, t_ns: int) -> tuple[float, float]:
        goal = self._goal
        if goal is None or goal.yielded or t_ns < goal.command.t_ns + self.params.latency_ns:
            return (0.0, 0.0)
        dx, dy = goal.x_mm - hand_x, goal.y_mm - hand_y
        within = math.hypot(dx, dy) <= self.params.reach_mm
        if within:
            goal.engaged = True
            return (dx, dy)
        if goal.engaged:
            goal.yielded = True  # the hand took it away: the person's way, until the next command
        return (0.0, 0.0)

    def move(self, tip: TipPosition) -> RobotTip:
        """The effective tip at ``tip``'s time: the offset moved (at bounded speed) towards where
        the goal wants it, added to where the hand holds the tip."""
        t_ns = tip.t_ns
        dt_s = 0.0 if self._last_ns is None else max(0, t_ns - self._last_ns) / 1e9
        self._last_ns = t_ns
        # an untracked hand: the robot holds still in neutral
        want = self._desired(tip.x_mm, tip.y_mm, t_ns) if tip.valid else (0.0, 0.0)
        ox, oy = self.offset
        gap = math.hypot(want[0] - ox, want[1] - oy)
        step = self.params.speed_mm_s * dt_s
        if gap <= step:
            ox, oy = want
        elif gap > 0:
            ox, oy = ox + (want[0] - ox) * step / gap, oy + (want[1] - oy) * step / gap
        self.offset = (ox, oy)
        goal = self._goal
        return RobotTip(
            t_ns=t_ns,
            hand_x_mm=tip.x_mm,
            hand_y_mm=tip.y_mm,
            offset_x_mm=ox,
            offset_y_mm=oy,
            x_mm=tip.x_mm + ox,
            y_mm=tip.y_mm + oy,
            goal_id=None if goal is None or goal.yielded else goal.command.target_id,
            command_seq=None if goal is None else goal.command.seq,
            command_t_ns=None if goal is None else goal.command.t_ns,
            received_ns=None if goal is None else goal.received_ns,
            yielded=goal is not None and goal.yielded,
        )
