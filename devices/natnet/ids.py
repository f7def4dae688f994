"""Well-known NatNet numbers: message ids, data-description types, default ports and group."""

from __future__ import annotations

from enum import IntEnum


class MessageId(IntEnum):
    """The ``uint16`` that starts every NatNet packet."""

    CONNECT = 0
    SERVERINFO = 1
    REQUEST = 2
    RESPONSE = 3
    REQUEST_MODELDEF = 4
    MODELDEF = 5
    REQUEST_FRAMEOFDATA = 6
    FRAMEOFDATA = 7
    MESSAGESTRING = 8
    DISCONNECT = 9
    KEEPALIVE = 10
    ECHOREQUEST = 12
    ECHORESPONSE = 13
    DISCOVERY = 14
    UNRECOGNIZED_REQUEST = 100


NAT_CONNECT = MessageId.CONNECT
NAT_SERVERINFO = MessageId.SERVERINFO
NAT_REQUEST = MessageId.REQUEST
NAT_RESPONSE = MessageId.RESPONSE
NAT_REQUEST_MODELDEF = MessageId.REQUEST_MODELDEF
NAT_MODELDEF = MessageId.MODELDEF
NAT_REQUEST_FRAMEOFDATA = MessageId.REQUEST_FRAMEOFDATA
NAT_FRAMEOFDATA = MessageId.FRAMEOFDATA
NAT_MESSAGESTRING = MessageId.MESSAGESTRING
NAT_DISCONNECT = MessageId.DISCONNECT
NAT_KEEPALIVE = MessageId.KEEPALIVE
NAT_ECHOREQUEST = MessageId.ECHOREQUEST
NAT_ECHORESPONSE = MessageId.ECHORESPONSE
NAT_DISCOVERY = MessageId.DISCOVERY
NAT_UNRECOGNIZED_REQUEST = MessageId.UNRECOGNIZED_REQUEST


class DescriptionType(IntEnum):
    """The ``int32`` tag of each entry in a model-definition packet."""

    MARKER_SET = 0
    RIGID_BODY = 1
    SKELETON = 2
    FORCE_PLATE = 3
    DEVICE = 4
    CAMERA = 5
    ASSET = 6


DEFAULT_COMMAND_PORT = 1510
DEFAULT_DATA_PORT = 1511
DEFAULT_MULTICAST_GROUP = "239.255.42.99"

#: Fixed size of the NUL-padded name in the sender block (``MAX_NAMELENGTH`` in NatNetTypes.h).
NAME_FIELD_BYTES = 256
#: Largest UDP payload over IPv4; no NatNet packet can be longer.
MAX_PACKET_BYTES = 65507
