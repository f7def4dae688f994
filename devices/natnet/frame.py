"""NAT_FRAMEOFDATA: one motion-capture frame.

Layout (NatNet SDK NatNetClient.py): frame number; marker sets; legacy "other" markers; rigid
bodies; skeletons (2.1+); assets (4.1+); labeled markers (2.3+); force plates (2.9+); devices
(2.11+); then the suffix: timecode, subframe, timestamp (double from 2.7, float before),
three high-resolution tick counts (3.0+), the precision timestamp (4.1+), frame params and a
4-byte end-of-data tag. From 4.1 every section count is followed by the section's byte count,
which the parser checks against what it read.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import ClassVar, TypeVar

from devices.natnet.errors import MalformedPacket
from devices.natnet.frame_parts import AnalogData, Asset, LabeledMarker, MarkerSet, RigidBody, Skeleton
from devices.natnet.ids import MessageId
from devices.natnet.version import Version
from devices.natnet.wire import Reader, Vec3, Writer

#: Frame ``params`` bits.
FRAME_RECORDING = 0x01
FRAME_MODELS_CHANGED = 0x02

T = TypeVar("T")


@dataclass(frozen=True)
class FrameOfData:
    """Everything Motive streams for one camera frame. Positions in metres, ticks on the
    server's high-resolution clock (see :attr:`ServerInfo.high_res_clock_hz`)."""

    message_id: ClassVar[MessageId] = MessageId.FRAMEOFDATA
    frame_number: int
    marker_sets: tuple[MarkerSet, ...] = ()
    other_markers_m: tuple[Vec3, ...] = ()
    rigid_bodies: tuple[RigidBody, ...] = ()
    skeletons: tuple[Skeleton, ...] = ()
    assets: tuple[Asset, ...] = ()
    labeled_markers: tuple[LabeledMarker, ...] = ()
    force_plates: tuple[AnalogData, ...] = ()
    devices: tuple[AnalogData, ...] = ()
    timecode: int = 0
    timecode_subframe: int = 0
    timestamp_s: float = 0.0
    camera_mid_exposure_ticks: int = 0
    camera_data_received_ticks: int = 0
    transmit_ticks: int = 0
    precision_timestamp_s: int = 0
    precision_timestamp_frac: int = 0
    params: int = 0

    def rigid_body(self, body_id: int) -> RigidBody | None:
        """The body with streaming id ``body_id``, or ``None`` if this frame does not carry it."""
        return next((b for b in self.rigid_bodies if b.id == body_id), None)

    @property
    def is_recording(self) -> bool:
        return bool(self.params & FRAME_RECORDING)

    @property
    def tracked_models_changed(self) -> bool:
        return bool(self.params & FRAME_MODELS_CHANGED)

    @classmethod
    def read(cls, r: Reader, version: Version) -> FrameOfData:
        v = version
        frame_number = r.i32("frame number")
        marker_sets = _read_section(r, v, "marker sets", 5, MarkerSet.read)
        others = _read_section(r, v, "other markers", 12, lambda r, v: r.vec3("other marker"))
        bodies = _read_section(r, v, "rigid bodies", 28, RigidBody.read)
        skeletons = _read_section(r, v, "skeletons", 8, Skeleton.read) if v.at_least(2, 1) else ()
        assets = _read_section(r, v, "assets", 12, Asset.read) if v.at_least(4, 1) else ()
        labeled = _read_section(r, v, "labeled markers", 20, LabeledMarker.read) if v.at_least(2, 3) else ()
        plates = _read_section(r, v, "force plates", 8, AnalogData.read) if v.at_least(2, 9) else ()
        devices = _read_section(r, v, "devices", 8, AnalogData.read) if v.at_least(2, 11) else ()
        return cls(
            frame_number,
            marker_sets,
            others,
            bodies,
            skeletons,
            assets,
            labeled,
            plates,
            devices,
            *_read_suffix(r, v),
        )

    def write(self, w: Writer, version: Version) -> None:
        v = version
        w.i32(self.frame_number)
        _write_section(w, v, self.marker_sets, lambda w, m, v: m.write(w, v))
        _write_section(w, v, self.other_markers_m, lambda w, p, v: w.vec3(p))
        _write_section(w, v, self.rigid_bodies, lambda w, b, v: b.write(w, v))
        if v.at_least(2, 1):
            _write_section(w, v, self.skeletons, lambda w, s, v: s.write(w, v))
        if v.at_least(4, 1):
            _write_section(w, v, self.assets, lambda w, a, v: a.write(w, v))
        if v.at_least(2, 3):
            _write_section(w, v, self.labeled_markers, lambda w, m, v: m.write(w, v))
        if v.at_least(2, 9):
            _write_section(w, v, self.force_plates, lambda w, d, v: d.write(w, v))
        if v.at_least(2, 11):
            _write_section(w, v, self.devices, lambda w, d, v: d.write(w, v))
        self._write_suffix(w, v)

    def _write_suffix(self, w: Writer, v: Version) -> None:
        w.u32(self.timecode)
        w.u32(self.timecode_subframe)
        if v.at_least(2, 7):
            w.f64(self.timestamp_s)
        else:
            w.f32(self.timestamp_s)
        if v.at_least(3):
            w.u64(self.camera_mid_exposure_ticks)
            w.u64(self.camera_data_received_ticks)
            w.u64(self.transmit_ticks)
        if v.at_least(4, 1):
            w.u32(self.precision_timestamp_s)
            w.u32(self.precision_timestamp_frac)
        w.i16(self.params)
        w.i32(0)  # end-of-data tag


def _read_suffix(r: Reader, v: Version) -> tuple[int, int, float, int, int, int, int, int, int]:
    timecode = r.u32("timecode")
    subframe = r.u32("timecode subframe")
    timestamp = r.f64("timestamp") if v.at_least(2, 7) else r.f32("timestamp")
    ticks = (0, 0, 0)
    if v.at_least(3):
        ticks = (r.u64("mid-exposure ticks"), r.u64("data-received ticks"), r.u64("transmit ticks"))
    precision = (r.u32("precision timestamp"), r.u32("precision fraction")) if v.at_least(4, 1) else (0, 0)
    params = r.i16("frame params")
    r.i32("end-of-data tag")
    return (timecode, subframe, timestamp, *ticks, *precision, params)


def _read_section(
    r: Reader, version: Version, what: str, item_bytes: int, read_item: Callable[[Reader, Version], T]
) -> tuple[T, ...]:
    n = r.count(f"{what} count", item_bytes)
    if not version.at_least(4, 1):
        return tuple(read_item(r, version) for _ in range(n))
    at = r.offset
    size = r.count(f"{what} byte count", 1)
    start = r.offset
    items = tuple(read_item(r, version) for _ in range(n))
    if r.offset - start != size:
        held = r.offset - start
        raise MalformedPacket(f"{what}: byte count {size} at offset {at} but the section holds {held}")
    return items


def _write_section(
    w: Writer, version: Version, items: Sequence[T], write_item: Callable[[Writer, T, Version], None]
) -> None:
    w.i32(len(items))
    at = w.placeholder_i32() if version.at_least(4, 1) else -1
    start = len(w)
    for item in items:
        write_item(w, item, version)
    if at >= 0:
        w.patch_i32(at, len(w) - start)
