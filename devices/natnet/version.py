"""NatNet versions, compared as whole tuples (3.10 is newer than 3.9, 4.0 newer than 3.99)."""

from __future__ import annotations

from dataclasses import dataclass

from devices.natnet.errors import UnsupportedVersion


@dataclass(frozen=True, order=True)
class Version:
    """A four-part version ``major.minor.build.revision``, one byte each on the wire."""

    major: int
    minor: int = 0
    build: int = 0
    revision: int = 0

    def __post_init__(self) -> None:
        for part in (self.major, self.minor, self.build, self.revision):
            if not 0 <= part <= 255:
                raise UnsupportedVersion(f"version part {part} of {self.parts()} is outside 0..255")

    def parts(self) -> tuple[int, int, int, int]:
        return (self.major, self.minor, self.build, self.revision)

    def at_least(self, major: int, minor: int = 0) -> bool:
        """True if this version is ``major.minor`` or newer."""
        return (self.major, self.minor) >= (major, minor)

    def __str__(self) -> str:
        return ".".join(str(p) for p in self.parts())


NATNET_2_0 = Version(2, 0)
NATNET_3_0 = Version(3, 0)
NATNET_4_0 = Version(4, 0)
NATNET_4_1 = Version(4, 1)
NATNET_4_2 = Version(4, 2)

#: Oldest and newest bitstream this package reads and writes.
OLDEST = NATNET_2_0
NEWEST = NATNET_4_2


def check_supported(version: Version) -> Version:
    """Return ``version`` if this package can parse it, else raise :class:`UnsupportedVersion`."""
    if not OLDEST <= version < Version(NEWEST.major + 1):
        raise UnsupportedVersion(f"NatNet {version} is not supported (expected {OLDEST} to {NEWEST}.x)")
    return version
