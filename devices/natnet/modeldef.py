"""NAT_MODELDEF: the data descriptions (marker sets, rigid bodies, skeletons, cameras).

Version differences (NatNetClient.py of the NatNet SDK): rigid bodies have names from 2.0 and
marker offsets from 3.0, marker names from 4.0, a rotation offset from 4.2; from 4.1 every entry
carries its byte count, which lets us keep types we do not decode (force plates, devices, assets)
as raw bytes. Before 4.1 those types cannot be skipped and are rejected.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, TypeAlias

from devices.natnet.errors import MalformedPacket
from devices.natnet.ids import DescriptionType, MessageId
from devices.natnet.version import Version
from devices.natnet.wire import Quat, Reader, Vec3, Writer

IDENTITY_XYZW: Quat = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class MarkerSetDescription:
    """A named set of markers (a rigid body's, or Motive's catch-all ``"all"``)."""

    name: str
    marker_names: tuple[str, ...]

    @classmethod
    def read(cls, r: Reader, version: Version) -> MarkerSetDescription:
        name = r.cstring("marker set name")
        n = r.count("marker set marker count", 1)
        return cls(name, tuple(r.cstring("marker name") for _ in range(n)))

    def write(self, w: Writer, version: Version) -> None:
        w.cstring(self.name)
        w.i32(len(self.marker_names))
        for marker in self.marker_names:
            w.cstring(marker)


@dataclass(frozen=True)
class RigidBodyMarker:
    """A marker of a rigid body, in the body's frame (metres); ``name`` is empty before 4.0."""

    offset_m: Vec3
    active_label: int = 0
    name: str = ""


@dataclass(frozen=True)
class RigidBodyDescription:
    """A rigid body: ``id`` is the streaming id that frames carry, ``parent_id`` -1 if none."""

    name: str
    id: int
    parent_id: int
    offset_m: Vec3
    markers: tuple[RigidBodyMarker, ...] = ()
    rotation_offset_xyzw: Quat | None = None

    @classmethod
    def read(cls, r: Reader, version: Version) -> RigidBodyDescription:
        name = r.cstring("rigid body name") if version.at_least(2) else ""
        body_id = r.i32("rigid body id")
        parent = r.i32("rigid body parent id")
        offset = r.vec3("rigid body offset")
        rotation = r.quat("rigid body rotation offset") if version.at_least(4, 2) else None
        markers = _read_markers(r, version) if version.at_least(3) else ()
        return cls(name, body_id, parent, offset, markers, rotation)

    def write(self, w: Writer, version: Version) -> None:
        if version.at_least(2):
            w.cstring(self.name)
        w.i32(self.id)
        w.i32(self.parent_id)
        w.vec3(self.offset_m)
        if version.at_least(4, 2):
            w.quat(self.rotation_offset_xyzw or IDENTITY_XYZW)
        if version.at_least(3):
            _write_markers(w, version, self.markers)


def _read_markers(r: Reader, version: Version) -> tuple[RigidBodyMarker, ...]:
    # Three parallel arrays: all offsets, then all active labels, then (4.0+) all names.
    n = r.count("rigid body marker count", 16)
    offsets = [r.vec3("rigid body marker offset") for _ in range(n)]
    labels = [r.i32("rigid body marker active label") for _ in range(n)]
    names = [r.cstring("rigid body marker name") for _ in range(n)] if version.at_least(4) else [""] * n
    return tuple(RigidBodyMarker(o, a, s) for o, a, s in zip(offsets, labels, names, strict=True))


def _write_markers(w: Writer, version: Version, markers: tuple[RigidBodyMarker, ...]) -> None:
    w.i32(len(markers))
    for m in markers:
        w.vec3(m.offset_m)
    for m in markers:
        w.i32(m.active_label)
    if version.at_least(4):
        for m in markers:
            w.cstring(m.name)


@dataclass(frozen=True)
class SkeletonDescription:
    """A skeleton: its bones are rigid-body descriptions."""

    name: str
    id: int
    bones: tuple[RigidBodyDescription, ...]

    @classmethod
    def read(cls, r: Reader, version: Version) -> SkeletonDescription:
        name = r.cstring("skeleton name")
        skeleton_id = r.i32("skeleton id")
        n = r.count("skeleton bone count", 20)
        return cls(name, skeleton_id, tuple(RigidBodyDescription.read(r, version) for _ in range(n)))

    def write(self, w: Writer, version: Version) -> None:
        w.cstring(self.name)
        w.i32(self.id)
        w.i32(len(self.bones))
        for bone in self.bones:
            bone.write(w, version)


@dataclass(frozen=True)
class CameraDescription:
    """A camera's pose in Motive's frame."""

    name: str
    position_m: Vec3
    orientation_xyzw: Quat

    @classmethod
    def read(cls, r: Reader, version: Version) -> CameraDescription:
        return cls(r.cstring("camera name"), r.vec3("camera position"), r.quat("camera orientation"))

    def write(self, w: Writer, version: Version) -> None:
        w.cstring(self.name)
        w.vec3(self.position_m)
        w.quat(self.orientation_xyzw)


@dataclass(frozen=True)
class RawDescription:
    """An entry kept undecoded (NatNet 4.1+ only, where its byte count is on the wire)."""

    type: int
    payload: bytes


Decoded: TypeAlias = MarkerSetDescription | RigidBodyDescription | SkeletonDescription | CameraDescription
Description: TypeAlias = Decoded | RawDescription

_DECODED: dict[int, type[Decoded]] = {
    DescriptionType.MARKER_SET: MarkerSetDescription,
    DescriptionType.RIGID_BODY: RigidBodyDescription,
    DescriptionType.SKELETON: SkeletonDescription,
    DescriptionType.CAMERA: CameraDescription,
}
_TYPE_OF = {cls: tag for tag, cls in _DECODED.items()}


@dataclass(frozen=True)
class ModelDefinitions:
    """NAT_MODELDEF: every data description, in the server's order."""

    message_id: ClassVar[MessageId] = MessageId.MODELDEF
    descriptions: tuple[Description, ...]

    @property
    def rigid_bodies(self) -> tuple[RigidBodyDescription, ...]:
        return tuple(d for d in self.descriptions if isinstance(d, RigidBodyDescription))

    @property
    def marker_sets(self) -> tuple[MarkerSetDescription, ...]:
        return tuple(d for d in self.descriptions if isinstance(d, MarkerSetDescription))

    @property
    def skeletons(self) -> tuple[SkeletonDescription, ...]:
        return tuple(d for d in self.descriptions if isinstance(d, SkeletonDescription))

    def body_names(self) -> dict[int, str]:
        """Rigid-body streaming id → name."""
        return {b.id: b.name for b in self.rigid_bodies}

    @classmethod
    def read(cls, r: Reader, version: Version) -> ModelDefinitions:
        n = r.count("data description count", 4)
        return cls(tuple(_read_description(r, version) for _ in range(n)))

    def write(self, w: Writer, version: Version) -> None:
        w.i32(len(self.descriptions))
        for d in self.descriptions:
            _write_description(w, version, d)


def _read_description(r: Reader, version: Version) -> Description:
    at = r.offset
    tag = r.i32("data description type")
    sized = version.at_least(4, 1)
    size = r.count("data description byte count", 1) if sized else -1
    start = r.offset
    decoder = _DECODED.get(tag)
    if decoder is None:
        if not sized:
            raise MalformedPacket(
                f"data description type {tag} at offset {at} cannot be decoded in NatNet {version}"
            )
        return RawDescription(tag, r.raw(size, f"data description type {tag}"))
    description = decoder.read(r, version)
    if sized and r.offset - start != size:
        raise MalformedPacket(
            f"data description type {tag} at offset {at} declares {size} bytes but holds {r.offset - start}"
        )
    return description


def _write_description(w: Writer, version: Version, d: Description) -> None:
    sized = version.at_least(4, 1)
    if isinstance(d, RawDescription):
        if not sized:
            raise ValueError(f"a raw data description (type {d.type}) needs NatNet 4.1+, not {version}")
        w.i32(d.type)
        w.i32(len(d.payload))
        w.raw(d.payload)
        return
    w.i32(_TYPE_OF[type(d)])
    at = w.placeholder_i32() if sized else -1
    start = len(w)
    d.write(w, version)
    if sized:
        w.patch_i32(at, len(w) - start)
