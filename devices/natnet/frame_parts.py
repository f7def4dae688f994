"""The records inside a NAT_FRAMEOFDATA packet: markers, rigid bodies, skeletons, assets, analog."""

from __future__ import annotations

from dataclasses import dataclass

from devices.natnet.version import NATNET_3_0, Version
from devices.natnet.wire import Quat, Reader, Vec3, Writer

#: Rigid-body ``params`` bit: Motive tracked the body in this frame.
TRACKING_VALID = 0x01

#: Labeled-marker ``params`` bits.
MARKER_OCCLUDED = 0x01
MARKER_POINT_CLOUD_SOLVED = 0x02
MARKER_MODEL_SOLVED = 0x04
MARKER_HAS_MODEL = 0x08
MARKER_UNLABELED = 0x10
MARKER_ACTIVE = 0x20


@dataclass(frozen=True)
class MarkerSet:
    """The positions (metres) of a named marker set's markers in this frame."""

    name: str
    positions_m: tuple[Vec3, ...]

    @classmethod
    def read(cls, r: Reader, version: Version) -> MarkerSet:
        name = r.cstring("marker set name")
        n = r.count("marker set marker count", 12)
        return cls(name, tuple(r.vec3("marker position") for _ in range(n)))

    def write(self, w: Writer, version: Version) -> None:
        w.cstring(self.name)
        w.i32(len(self.positions_m))
        for p in self.positions_m:
            w.vec3(p)


@dataclass(frozen=True)
class RigidBodyMarkerData:
    """A rigid body's marker as sent inside the body before NatNet 3.0."""

    position_m: Vec3
    id: int = 0
    size_m: float = 0.0


@dataclass(frozen=True)
class RigidBody:
    """One rigid body in one frame: position in metres, orientation as a unit quaternion x, y, z, w.

    ``params`` bit 0x01 is Motive's "tracking valid"; an occluded body keeps its last pose with
    the bit cleared. ``markers`` is filled only for NatNet < 3.0 (later, markers are in the
    model definitions).
    """

    id: int
    position_m: Vec3
    orientation_xyzw: Quat
    mean_error_m: float = 0.0
    params: int = TRACKING_VALID
    markers: tuple[RigidBodyMarkerData, ...] = ()

    @property
    def tracking_valid(self) -> bool:
        return bool(self.params & TRACKING_VALID)

    @classmethod
    def read(cls, r: Reader, version: Version) -> RigidBody:
        body_id = r.i32("rigid body id")
        position = r.vec3("rigid body position")
        orientation = r.quat("rigid body orientation")
        markers = _read_legacy_markers(r, version) if not version.at_least(3) else ()
        error = r.f32("rigid body mean error") if version.at_least(2) else 0.0
        params = r.i16("rigid body params") if version.at_least(2, 6) else TRACKING_VALID
        return cls(body_id, position, orientation, error, params, markers)

    def write(self, w: Writer, version: Version) -> None:
        w.i32(self.id)
        w.vec3(self.position_m)
        w.quat(self.orientation_xyzw)
        if not version.at_least(3):
            _write_legacy_markers(w, version, self.markers)
        if version.at_least(2):
            w.f32(self.mean_error_m)
        if version.at_least(2, 6):
            w.i16(self.params)


def _read_legacy_markers(r: Reader, version: Version) -> tuple[RigidBodyMarkerData, ...]:
    n = r.count("rigid body marker count", 20 if version.at_least(2) else 12)
    positions = [r.vec3("rigid body marker position") for _ in range(n)]
    if not version.at_least(2):
        return tuple(RigidBodyMarkerData(p) for p in positions)
    ids = [r.i32("rigid body marker id") for _ in range(n)]
    sizes = [r.f32("rigid body marker size") for _ in range(n)]
    return tuple(RigidBodyMarkerData(p, i, s) for p, i, s in zip(positions, ids, sizes, strict=True))


def _write_legacy_markers(w: Writer, version: Version, markers: tuple[RigidBodyMarkerData, ...]) -> None:
    w.i32(len(markers))
    for m in markers:
        w.vec3(m.position_m)
    if version.at_least(2):
        for m in markers:
            w.i32(m.id)
        for m in markers:
            w.f32(m.size_m)


@dataclass(frozen=True)
class Skeleton:
    """A skeleton's bones, each a rigid body."""

    id: int
    bones: tuple[RigidBody, ...]

    @classmethod
    def read(cls, r: Reader, version: Version) -> Skeleton:
        skeleton_id = r.i32("skeleton id")
        n = r.count("skeleton bone count", 28)
        return cls(skeleton_id, tuple(RigidBody.read(r, version) for _ in range(n)))

    def write(self, w: Writer, version: Version) -> None:
        w.i32(self.id)
        w.i32(len(self.bones))
        for bone in self.bones:
            bone.write(w, version)


@dataclass(frozen=True)
class LabeledMarker:
    """A labeled marker. ``id`` packs ``model_id << 16 | marker_id``; model 0 is unlabeled."""

    id: int
    position_m: Vec3
    size_m: float
    params: int = 0
    residual_m: float = 0.0

    @property
    def model_id(self) -> int:
        return self.id >> 16

    @property
    def marker_id(self) -> int:
        return self.id & 0xFFFF

    @property
    def occluded(self) -> bool:
        return bool(self.params & MARKER_OCCLUDED)

    @classmethod
    def read(cls, r: Reader, version: Version) -> LabeledMarker:
        marker_id = r.u32("labeled marker id")
        position = r.vec3("labeled marker position")
        size = r.f32("labeled marker size")
        params = r.i16("labeled marker params") if version.at_least(2, 6) else 0
        residual = r.f32("labeled marker residual") if version.at_least(3) else 0.0
        return cls(marker_id, position, size, params, residual)

    def write(self, w: Writer, version: Version) -> None:
        w.u32(self.id)
        w.vec3(self.position_m)
        w.f32(self.size_m)
        if version.at_least(2, 6):
            w.i16(self.params)
        if version.at_least(3):
            w.f32(self.residual_m)


@dataclass(frozen=True)
class AnalogData:
    """A force plate's or device's samples in this frame: per channel, the sub-frame values."""

    id: int
    channels: tuple[tuple[float, ...], ...]

    @classmethod
    def read(cls, r: Reader, version: Version) -> AnalogData:
        analog_id = r.i32("analog id")
        n = r.count("analog channel count", 4)
        channels = []
        for _ in range(n):
            frames = r.count("analog frame count", 4)
            channels.append(tuple(r.f32("analog value") for _ in range(frames)))
        return cls(analog_id, tuple(channels))

    def write(self, w: Writer, version: Version) -> None:
        w.i32(self.id)
        w.i32(len(self.channels))
        for channel in self.channels:
            w.i32(len(channel))
            for value in channel:
                w.f32(value)


@dataclass(frozen=True)
class Asset:
    """A NatNet 4.1+ asset (e.g. a trained markerset): its bodies and markers."""

    id: int
    rigid_bodies: tuple[RigidBody, ...]
    markers: tuple[LabeledMarker, ...]

    @classmethod
    def read(cls, r: Reader, version: Version) -> Asset:
        # Asset bodies and markers use the NatNet 3.0 rigid-body and labeled-marker layouts.
        asset_id = r.i32("asset id")
        n_bodies = r.count("asset rigid body count", 38)
        bodies = tuple(RigidBody.read(r, NATNET_3_0) for _ in range(n_bodies))
        n_markers = r.count("asset marker count", 26)
        return cls(asset_id, bodies, tuple(LabeledMarker.read(r, NATNET_3_0) for _ in range(n_markers)))

    def write(self, w: Writer, version: Version) -> None:
        w.i32(self.id)
        w.i32(len(self.rigid_bodies))
        for body in self.rigid_bodies:
            body.write(w, NATNET_3_0)
        w.i32(len(self.markers))
        for marker in self.markers:
            marker.write(w, NATNET_3_0)
