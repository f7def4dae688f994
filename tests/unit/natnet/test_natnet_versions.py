"""NatNet 2.x and 4.x layouts, checked against our own serializer (no real bytes for them here):
round trips at every version, and the byte-level differences between versions."""

from __future__ import annotations

import struct

import pytest

from devices.natnet.errors import MalformedPacket, UnsupportedVersion
from devices.natnet.frame import FrameOfData
from devices.natnet.frame_parts import (
    AnalogData,
    Asset,
    LabeledMarker,
    MarkerSet,
    RigidBody,
    RigidBodyMarkerData,
    Skeleton,
)
from devices.natnet.modeldef import (
    CameraDescription,
    MarkerSetDescription,
    ModelDefinitions,
    RawDescription,
    RigidBodyDescription,
    RigidBodyMarker,
    SkeletonDescription,
)
from devices.natnet.protocol import decode_packet, encode_packet
from devices.natnet.sender import Connect, ConnectionOptions, Sender, ServerInfo
from devices.natnet.simple import MessageString, Request, Response
from devices.natnet.version import NATNET_3_0, NATNET_4_0, NATNET_4_1, NATNET_4_2, Version

VERSIONS = [
    Version(2, 0),
    Version(2, 5),
    Version(2, 6),
    Version(2, 9),
    Version(2, 11),
    Version(3, 0),
    Version(3, 1),
    Version(4, 0),
    Version(4, 1),
    Version(4, 2),
]


def body(body_id: int, v: Version, params: int = 1) -> RigidBody:
    """A body with float32-exact values; before 3.0 it carries its markers (ids and sizes from 2.0)."""
    if v.at_least(3):
        markers: tuple[RigidBodyMarkerData, ...] = ()
    elif v.at_least(2):
        markers = (RigidBodyMarkerData((0.5, 0.25, -0.125), 3, 0.015625),)
    else:
        markers = (RigidBodyMarkerData((0.5, 0.25, -0.125)),)
    error = 0.0009765625 if v.at_least(2) else 0.0
    return RigidBody(
        body_id,
        (0.5, 1.25, -0.75),
        (0.0, 0.5, 0.0, -0.875),
        error,
        params if v.at_least(2, 6) else 1,
        markers,
    )


def frame_for(v: Version) -> FrameOfData:
    """A frame with every section this version carries filled, and float32-exact values."""
    marker = LabeledMarker(
        7 << 16 | 2,
        (0.5, 0.5, 0.5),
        0.0234375,
        11 if v.at_least(2, 6) else 0,
        0.00048828125 if v.at_least(3) else 0.0,
    )
    asset = Asset(9, (body(90, NATNET_3_0),), (LabeledMarker(9 << 16 | 1, (1.0, 1.0, 1.0), 0.5, 2, 0.25),))
    return FrameOfData(
        frame_number=269007,
        marker_sets=(MarkerSet("tool", ((1.0, 2.0, 3.0), (-1.0, -2.0, -3.0))), MarkerSet("all", ())),
        other_markers_m=((0.125, 0.25, 0.375),),
        rigid_bodies=(body(1, v), body(7, v, params=0)),
        skeletons=(Skeleton(3, (body(30, v), body(31, v))),) if v.at_least(2, 1) else (),
        assets=(asset,) if v.at_least(4, 1) else (),
        labeled_markers=(marker,) if v.at_least(2, 3) else (),
        force_plates=(AnalogData(1, ((1.5, 2.5), (3.5,))),) if v.at_least(2, 9) else (),
        devices=(AnalogData(2, ((0.75,),)),) if v.at_least(2, 11) else (),
        timecode=0x01020304,
        timecode_subframe=5,
        timestamp_s=8966.9 if v.at_least(2, 7) else 8966.5,
        camera_mid_exposure_ticks=2**64 - 3 if v.at_least(3) else 0,
        camera_data_received_ticks=2**63 + 1 if v.at_least(3) else 0,
        transmit_ticks=2**64 - 1 if v.at_least(3) else 0,
        precision_timestamp_s=1_700_000_000 if v.at_least(4, 1) else 0,
        precision_timestamp_frac=123_456 if v.at_least(4, 1) else 0,
        params=0x02,
    )


def modeldefs_for(v: Version) -> ModelDefinitions:
    markers = (RigidBodyMarker((0.5, 0.0, 0.25), 4, "tip" if v.at_least(4) else ""),) if v.at_least(3) else ()
    rb = RigidBodyDescription(
        "robot" if v.at_least(2) else "",
        1,
        -1,
        (0.0, 0.125, 0.0),
        markers,
        (0.0, 0.0, 0.5, 0.875) if v.at_least(4, 2) else None,
    )
    descriptions: list = [
        rb,
        MarkerSetDescription("robot", ("m1", "m2")),
        SkeletonDescription("s", 3, (rb,)),
        CameraDescription("cam0", (1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0)),
    ]
    if v.at_least(4, 1):
        descriptions.append(RawDescription(3, b"force plate bytes kept as they came"))
    return ModelDefinitions(tuple(descriptions))


@pytest.mark.parametrize("version", VERSIONS, ids=str)
def test_frame_round_trip(version: Version) -> None:
    frame = frame_for(version)
    data = encode_packet(frame, version)
    assert decode_packet(data, version) == frame
    assert encode_packet(decode_packet(data, version), version) == data


@pytest.mark.parametrize("version", VERSIONS, ids=str)
def test_model_definitions_round_trip(version: Version) -> None:
    defs = modeldefs_for(version)
    data = encode_packet(defs, version)
    assert decode_packet(data, version) == defs


def test_uint64_ticks_are_unsigned_and_exact() -> None:
    data = encode_packet(frame_for(NATNET_3_0), NATNET_3_0)
    frame = decode_packet(data, NATNET_3_0)
    assert isinstance(frame, FrameOfData)
    assert frame.transmit_ticks == 2**64 - 1 and frame.camera_data_received_ticks == 2**63 + 1


def test_4_1_adds_section_byte_counts_assets_and_precision_timestamp() -> None:
    frame = frame_for(NATNET_4_0)  # no assets: the 4.1 packet differs only by layout
    v40, v41 = encode_packet(frame, NATNET_4_0), encode_packet(frame, NATNET_4_1)
    # eight section byte counts, one (empty) asset section count, the 8-byte precision timestamp
    assert len(v41) - len(v40) == 8 * 4 + 4 + 8
    # marker sets section: count then byte count at payload offsets 4 and 8
    count, size = struct.unpack_from("<ii", v41, 4 + 4)
    marker_sets_bytes = len(b"tool\0") + 4 + 24 + len(b"all\0") + 4
    assert (count, size) == (2, marker_sets_bytes)


def test_4_1_section_byte_count_is_checked() -> None:
    data = bytearray(encode_packet(frame_for(NATNET_4_1), NATNET_4_1))
    struct.pack_into("<i", data, 4 + 8, 40)  # marker-set section claims 40 of its 41 bytes
    with pytest.raises(MalformedPacket, match=r"marker sets: byte count 40 at offset 12 but .* holds 41"):
        decode_packet(bytes(data), NATNET_4_1)


def test_4_1_precision_timestamp_sits_before_frame_params() -> None:
    data = encode_packet(frame_for(NATNET_4_1), NATNET_4_1)
    secs, frac, params, eod = struct.unpack_from("<IIhi", data, len(data) - 14)
    assert (secs, frac, params, eod) == (1_700_000_000, 123_456, 0x02, 0)


def test_4_2_rigid_body_description_has_rotation_offset_after_position_offset() -> None:
    rb = RigidBodyDescription("robot", 1, -1, (0.0, 0.125, 0.0), (), (0.0, 0.0, 0.5, 0.875))
    data = encode_packet(ModelDefinitions((rb,)), NATNET_4_2)
    start = 4 + 4 + 4 + 4 + len(b"robot\0") + 4 + 4  # header, count, type, size, name, id, parent
    assert struct.unpack_from("<3f4fi", data, start) == (0.0, 0.125, 0.0, 0.0, 0.0, 0.5, 0.875, 0)
    older = decode_packet(encode_packet(ModelDefinitions((rb,)), NATNET_4_1), NATNET_4_1)
    assert isinstance(older, ModelDefinitions) and older.rigid_bodies[0].rotation_offset_xyzw is None


def test_4_0_adds_rigid_body_marker_names() -> None:
    rb = RigidBodyDescription("robot", 1, -1, (0.0, 0.0, 0.0), (RigidBodyMarker((0.0, 0.0, 0.0), 0, "tip"),))
    assert encode_packet(ModelDefinitions((rb,)), NATNET_4_0).endswith(b"tip\0")
    assert not encode_packet(ModelDefinitions((rb,)), NATNET_3_0).endswith(b"tip\0")


def test_raw_description_needs_4_1() -> None:
    raw = ModelDefinitions((RawDescription(3, b"x"),))
    assert decode_packet(encode_packet(raw, NATNET_4_1), NATNET_4_1) == raw
    with pytest.raises(ValueError, match=r"needs NatNet 4\.1"):
        encode_packet(raw, NATNET_3_0)
    payload = struct.pack("<ii", 1, 3) + b"x"  # one force-plate entry, no byte count before 4.1
    with pytest.raises(MalformedPacket, match=r"type 3 at offset 8 cannot be decoded in NatNet 3\.0"):
        decode_packet(struct.pack("<HH", 5, len(payload)) + payload, NATNET_3_0)


def test_versions_compare_as_tuples() -> None:
    assert Version(3, 10) > Version(3, 9)
    assert Version(4, 0) > Version(3, 99)
    assert Version(4, 1).at_least(4, 1) and not Version(4, 0).at_least(4, 1)
    assert Version(10, 0).at_least(4, 2)
    assert str(Version(3, 0, 1, 2)) == "3.0.1.2"
    with pytest.raises(UnsupportedVersion):
        encode_packet(frame_for(NATNET_3_0), Version(5, 0))
    with pytest.raises(UnsupportedVersion):
        Version(256)


def test_legacy_server_info_has_no_stream_description() -> None:
    info = ServerInfo(Sender("Motive", Version(1, 10), Version(2, 10)), None)
    data = encode_packet(info)
    assert len(data) == 4 + 264
    assert decode_packet(data) == info


@pytest.mark.parametrize(
    "message",
    [
        Connect(Sender("client", Version(1, 2, 3, 4), NATNET_4_1), ConnectionOptions(True, NATNET_4_1)),
        Request("Bitstream,4.1"),
        Response(-1),
        Response("Bitstream,4.1"),
        MessageString("hello"),
    ],
    ids=lambda m: type(m).__name__,
)
def test_small_messages_round_trip(message: object) -> None:
    assert decode_packet(encode_packet(message)) == message  # type: ignore[arg-type]


def test_official_python_sample_connect_request_is_accepted() -> None:
    # NatNetClient.py 4.x: "Ping" in a 270-byte block, version 4.1 at bytes 265..268, plus one NUL.
    block = bytearray(270)
    block[0:4] = b"Ping"
    block[265:269] = bytes([4, 1, 0, 0])
    data = struct.pack("<HH", 0, len(block) + 1) + bytes(block) + b"\0"
    connect = decode_packet(data)
    assert isinstance(connect, Connect)
    assert connect.sender.name == "Ping"
    assert connect.options == ConnectionOptions(False, Version(4, 1))
