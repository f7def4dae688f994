"""Real NatNet 3.0 packets from Motive 2.1: every value of EXPECTED.md, every byte consumed,
and every packet written back byte for byte from its decoded values."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from devices.natnet.convert import latency_ns
from devices.natnet.frame import FrameOfData
from devices.natnet.frame_parts import MARKER_OCCLUDED
from devices.natnet.ids import MessageId
from devices.natnet.modeldef import MarkerSetDescription, ModelDefinitions, RigidBodyDescription
from devices.natnet.protocol import decode_packet, encode_packet
from devices.natnet.sender import Connect, Discovery, ServerInfo
from devices.natnet.simple import EchoRequest, EchoResponse, RequestModelDef
from devices.natnet.version import NATNET_3_0, Version
from tests.support.testdata import NATNET_FIXTURES

ALL_FIXTURES = sorted(p.name for p in NATNET_FIXTURES.glob("*.bin"))
V3 = NATNET_3_0


def assert_vec(actual: tuple[float, ...], expected: tuple[float, ...]) -> None:
    """EXPECTED.md gives 8 decimals: within half a unit of the last one, or one float32 step."""
    assert actual == pytest.approx(expected, abs=5e-9, rel=2**-23)


def test_all_nine_fixtures_are_present() -> None:
    assert len(ALL_FIXTURES) == 9


@pytest.mark.parametrize("name", ALL_FIXTURES)
def test_every_fixture_decodes_and_reencodes_byte_for_byte(name: str, packet: Callable[[str], bytes]) -> None:
    data = packet(name)
    decoded = decode_packet(data, V3)  # raises if any payload byte is left over
    assert int.from_bytes(data[2:4], "little") == len(data) - 4
    assert encode_packet(decoded, V3) == data


def test_frame(packet: Callable[[str], bytes]) -> None:
    data = packet("mocapframe_packet_v3.bin")
    frame = decode_packet(data, V3)
    assert isinstance(frame, FrameOfData)
    assert len(data) - 4 == 332
    assert frame.frame_number == 162734
    assert frame.marker_sets == ()
    assert len(frame.other_markers_m) == 5
    (body,) = frame.rigid_bodies
    assert body.id == 2
    assert_vec(body.position_m, (0.17444664, 1.44713140, -0.73430401))
    assert_vec(body.orientation_xyzw, (-0.05459423, 0.50994819, 0.04370357, -0.85735768))
    assert body.mean_error_m == pytest.approx(0.00051522, abs=5e-9)
    assert body.params == 0x0001 and body.tracking_valid
    assert frame.skeletons == () and frame.assets == ()
    assert len(frame.labeled_markers) == 6
    first, last = frame.labeled_markers[0], frame.labeled_markers[-1]
    assert (first.model_id, first.marker_id, first.id) == (2, 1, 2 << 16 | 1)
    assert_vec(first.position_m, (0.12721622, 1.50502753, -0.88582838))
    assert first.size_m == pytest.approx(0.02143982, abs=5e-9)
    assert first.params == 10 and not first.occluded
    assert first.residual_m == pytest.approx(0.00020748, abs=5e-9)
    assert (last.model_id, last.marker_id) == (0, 50007)
    assert_vec(last.position_m, (0.17081165, 1.50765908, -0.84023464))
    assert last.size_m == pytest.approx(0.02015734, abs=5e-9)
    assert last.params == 18
    assert last.residual_m == pytest.approx(0.00055938, abs=5e-9)
    assert frame.force_plates == () and frame.devices == ()
    assert (frame.timecode, frame.timecode_subframe) == (0, 0)
    assert frame.timestamp_s == pytest.approx(1356.116667, abs=1e-6)
    assert frame.camera_mid_exposure_ticks == 1416497730518
    assert frame.camera_data_received_ticks == 1416497745808
    assert frame.transmit_ticks == 1416497748722
    assert frame.params == 0 and not frame.is_recording and not frame.tracked_models_changed
    assert data[-4:] == b"\0\0\0\0"  # end-of-data tag


def test_frame_latency_from_high_resolution_ticks(packet: Callable[[str], bytes]) -> None:
    frame = decode_packet(packet("mocapframe_packet_v3.bin"), V3)
    info = decode_packet(packet("serverinfo_packet_v3.bin"), V3)
    assert isinstance(frame, FrameOfData) and isinstance(info, ServerInfo)
    latency = latency_ns(frame, info.high_res_clock_hz)
    assert latency == (1416497748722 - 1416497730518) * 10**9 // 3_312_787
    assert latency is not None and round(latency / 1e6, 2) == 5.50


def test_occluded_frame(packet: Callable[[str], bytes]) -> None:
    data = packet("mocapframe_packet_occluded_v3.bin")
    frame = decode_packet(data, V3)
    assert isinstance(frame, FrameOfData)
    assert len(data) - 4 == 361
    assert frame.frame_number == 269007
    assert [(m.name, len(m.positions_m)) for m in frame.marker_sets] == [("FakeTree", 5), ("all", 5)]
    assert frame.other_markers_m == ()
    (body,) = frame.rigid_bodies
    assert body.id == 7 and body.tracking_valid
    assert_vec(body.position_m, (-0.15413156, 0.28294480, 0.47066432))
    assert_vec(body.orientation_xyzw, (-0.00033393, -0.00014821, 0.00524858, -0.99998617))
    assert [(m.model_id, m.marker_id) for m in frame.labeled_markers] == [(7, 2), (7, 3), (7, 4), (7, 5)]
    occluded = [m.marker_id for m in frame.labeled_markers if m.params & MARKER_OCCLUDED]
    assert occluded == [2] and frame.labeled_markers[0].params == 11
    assert frame.timestamp_s == pytest.approx(8966.9, abs=1e-9)


@pytest.mark.parametrize(
    ("name", "cls"), [("connect_packet_v3.bin", Connect), ("discovery_packet_v3.bin", Discovery)]
)
def test_sender_block(name: str, cls: type[Connect], packet: Callable[[str], bytes]) -> None:
    message = decode_packet(packet(name), V3)
    assert type(message) is cls
    assert message.sender.name == "NatNetLib"
    assert message.sender.app_version == Version(3, 0, 0, 0)
    assert message.sender.natnet_version == Version(3, 0, 0, 0)
    assert message.options is None and message.sender.name_tail == b""


def test_server_info(packet: Callable[[str], bytes]) -> None:
    info = decode_packet(packet("serverinfo_packet_v3.bin"), V3)
    assert isinstance(info, ServerInfo)
    assert info.app_name == "Motive"
    assert info.app_version == Version(2, 1, 0, 0)
    assert info.natnet_version == Version(3, 0, 0, 0)
    assert info.high_res_clock_hz == 3_312_787
    assert info.data_port == 1511
    assert info.is_multicast is True
    assert info.multicast_group == "239.255.42.99"
    # Motive leaves stale bytes after the name's NUL; they are kept so the block round-trips.
    assert info.sender.name_tail.startswith(b"ib\0")


def test_request_model_def_is_empty(packet: Callable[[str], bytes]) -> None:
    assert decode_packet(packet("requestmodeldef_packet_v3.bin"), V3) == RequestModelDef()
    assert encode_packet(RequestModelDef()) == b"\x04\x00\x00\x00"


def test_model_definitions(packet: Callable[[str], bytes]) -> None:
    defs = decode_packet(packet("modeldef_packet_v3.bin"), V3)
    assert isinstance(defs, ModelDefinitions)
    assert len(defs.descriptions) == 3
    body, quad_set, all_set = defs.descriptions
    assert isinstance(body, RigidBodyDescription)
    assert (body.name, body.id, body.parent_id, body.offset_m) == ("RaceQuad", 2, -1, (0.0, 0.0, 0.0))
    assert len(body.markers) == 5 and body.rotation_offset_xyzw is None
    assert all(m.active_label == 0 and m.name == "" for m in body.markers)
    assert quad_set == MarkerSetDescription("RaceQuad", tuple(f"Marker{i}" for i in range(1, 6)))
    assert all_set == MarkerSetDescription("all", tuple(f"RaceQuad_{i}" for i in range(1, 6)))
    assert defs.body_names() == {2: "RaceQuad"}


def test_echo(packet: Callable[[str], bytes]) -> None:
    request_bytes, response_bytes = packet("echorequest_packet_v3.bin"), packet("echoresponse_packet_v3.bin")
    request = decode_packet(request_bytes, V3)
    response = decode_packet(response_bytes, V3)
    assert isinstance(request, EchoRequest) and isinstance(response, EchoResponse)
    assert request.message_id == MessageId.ECHOREQUEST == 12
    assert response.message_id == MessageId.ECHORESPONSE == 13
    assert request.client_time == int.from_bytes(request_bytes[4:12], "little")
    assert response.client_time == request.client_time
    assert response.server_ticks == int.from_bytes(response_bytes[12:20], "little")
