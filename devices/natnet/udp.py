"""The few socket set-ups NatNet needs: plain UDP, multicast receive, multicast send."""

from __future__ import annotations

import socket

#: Large enough for a burst of frames while the reader is busy.
RECEIVE_BUFFER_BYTES = 1 << 20


def open_udp(address: str, port: int) -> socket.socket:
    """A UDP socket bound to ``address:port`` (port 0: any free port)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        sock.bind((address, port))
    except OSError:
        sock.close()
        raise
    return sock


def open_multicast_receiver(group: str, port: int, interface: str) -> socket.socket:
    """A socket on ``port`` that has joined ``group`` on the interface with address ``interface``.

    SO_REUSEADDR lets several receivers on one machine share the group port, as Motive expects.
    """
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        sock.bind(("", port))
        membership = socket.inet_aton(group) + socket.inet_aton(interface)
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
    except OSError:
        sock.close()
        raise
    return sock


def open_multicast_sender(interface: str) -> socket.socket:
    """A socket that sends multicast out of ``interface``, one hop, looped back to this host."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    try:
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(interface))
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    except OSError:
        sock.close()
        raise
    return sock
