"""GAIPAT: a public dataset of real gaze and grasps during Lego Duplo assembly, as an offline source.

``import_gaipat_main(dataset, out, participants)`` (the ``blockcopy import gaipat`` command) writes
one of our MCAP recordings per participant and figure, with the channels and schemas of our own
recordings: table gaze as ``fusion/gaze``, the blocks and destinations as ``game/state``, grasps
and releases as ``game/events``, and the instruction screen's gaze as ``screen/gaze``. See
``docs/gaipat.md`` for the frame, the clock and the mapping.
"""

from __future__ import annotations

from devices.gaipat.errors import GaipatError, LayoutError, RowError
from devices.gaipat.importer import import_gaipat, import_gaipat_main
from devices.gaipat.report import ImportReport
from devices.gaipat.tables import Fault

__all__ = [
    "Fault",
    "GaipatError",
    "ImportReport",
    "LayoutError",
    "RowError",
    "import_gaipat",
    "import_gaipat_main",
]
