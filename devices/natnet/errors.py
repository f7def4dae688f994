"""The one exception family of the NatNet package.

Every fault in bytes from the network is a :class:`NatNetError`; the parser raises nothing else.
Each subclass names the counter a client bumps when it drops such a packet.
"""

from __future__ import annotations


class NatNetError(Exception):
    """Base of every NatNet fault: the message says what was wrong and at which byte offset."""

    counter = "malformed"


class TruncatedPacket(NatNetError):
    """The bytes end before the structure they declare does."""

    counter = "truncated"


class OversizedPacket(NatNetError):
    """More bytes than the header declares, or more than any NatNet packet can hold."""

    counter = "oversized"


class UnknownMessage(NatNetError):
    """A message id that NatNet does not define."""

    counter = "unknown"


class MalformedPacket(NatNetError):
    """The bytes are all there but do not make sense (bad count, bad text, bytes left over)."""

    counter = "malformed"


class UnsupportedVersion(NatNetError):
    """A NatNet version this implementation does not read or write."""

    counter = "unsupported"


class MissingRigidBody(NatNetError):
    """A rigid body asked for by id or name is not in the frame or the model definitions."""

    counter = "missing_body"


class NatNetTimeout(NatNetError):
    """The server did not answer in time."""

    counter = "timeout"
