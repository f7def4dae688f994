"""Little-endian, packed reading and writing with offsets in every error message.

NatNet structures are C structs sent without padding, so every field is read with an explicit
``struct`` format starting with ``<``. :class:`Reader` never lets ``struct.error``,
``IndexError`` or ``UnicodeDecodeError`` escape: each becomes a :class:`NatNetError` that names the
field and the byte offset from the start of the packet.
"""

from __future__ import annotations

import struct
from typing import Any, TypeAlias

from devices.natnet.errors import MalformedPacket, TruncatedPacket

Vec3: TypeAlias = tuple[float, float, float]
Quat: TypeAlias = tuple[float, float, float, float]

_I8 = struct.Struct("<B")
_I16 = struct.Struct("<h")
_U16 = struct.Struct("<H")
_I32 = struct.Struct("<i")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_F32 = struct.Struct("<f")
_F64 = struct.Struct("<d")
_VEC3 = struct.Struct("<3f")
_QUAT = struct.Struct("<4f")


class Reader:
    """A cursor over one packet; ``offset`` counts from the packet's first byte."""

    def __init__(self, data: bytes | bytearray | memoryview, offset: int = 0, end: int | None = None):
        self._data = memoryview(data).cast("B")
        self.offset = offset
        self.end = len(self._data) if end is None else end

    @property
    def remaining(self) -> int:
        return self.end - self.offset

    def _take(self, size: int, what: str) -> memoryview:
        if size > self.remaining:
            raise TruncatedPacket(
                f"{what}: needs {size} bytes at offset {self.offset}, only {self.remaining} left"
            )
        start = self.offset
        self.offset += size
        return self._data[start : self.offset]

    def _one(self, fmt: struct.Struct, what: str) -> Any:
        return fmt.unpack(self._take(fmt.size, what))[0]

    def u8(self, what: str) -> int:
        return int(self._one(_I8, what))

    def i16(self, what: str) -> int:
        return int(self._one(_I16, what))

    def u16(self, what: str) -> int:
        return int(self._one(_U16, what))

    def i32(self, what: str) -> int:
        return int(self._one(_I32, what))

    def u32(self, what: str) -> int:
        return int(self._one(_U32, what))

    def u64(self, what: str) -> int:
        return int(self._one(_U64, what))

    def f32(self, what: str) -> float:
        return float(self._one(_F32, what))

    def f64(self, what: str) -> float:
        return float(self._one(_F64, what))

    def vec3(self, what: str) -> Vec3:
        x, y, z = _VEC3.unpack(self._take(_VEC3.size, what))
        return (x, y, z)

    def quat(self, what: str) -> Quat:
        x, y, z, w = _QUAT.unpack(self._take(_QUAT.size, what))
        return (x, y, z, w)

    def raw(self, size: int, what: str) -> bytes:
        return bytes(self._take(size, what))

    def count(self, what: str, item_bytes: int) -> int:
        """An ``int32`` element count, checked against the bytes left (each item >= item_bytes)."""
        at = self.offset
        n = self.i32(what)
        if n < 0:
            raise MalformedPacket(f"{what}: negative count {n} at offset {at}")
        if n * item_bytes > self.remaining:
            raise TruncatedPacket(
                f"{what}: count {n} at offset {at} needs at least {n * item_bytes} bytes, "
                f"only {self.remaining} left"
            )
        return n

    def cstring(self, what: str) -> str:
        """A NUL-terminated UTF-8 string."""
        at = self.offset
        window = self._data[at : self.end]
        end = bytes(window).find(b"\0")
        if end < 0:
            raise TruncatedPacket(f"{what}: string at offset {at} has no NUL before the end of the packet")
        text = decode_text(bytes(window[:end]), what, at)
        self.offset = at + end + 1
        return text

    def fixed_string(self, size: int, what: str) -> tuple[str, bytes]:
        """A NUL-padded field of ``size`` bytes: the text, and any non-zero bytes after its NUL.

        Motive does not clear the buffer behind its name, so the tail can hold stale bytes; they
        are returned so that the packet can be written back byte for byte.
        """
        at = self.offset
        field = self.raw(size, what)
        end = field.find(b"\0")
        if end < 0:
            raise MalformedPacket(f"{what}: {size}-byte name field at offset {at} has no NUL")
        tail = field[end + 1 :]
        return decode_text(field[:end], what, at), (tail if any(tail) else b"")

    def expect_end(self, what: str) -> None:
        if self.remaining:
            raise MalformedPacket(f"{what}: {self.remaining} unparsed bytes at offset {self.offset}")


def decode_text(raw: bytes, what: str, at: int) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise MalformedPacket(f"{what}: text at offset {at} is not UTF-8 ({err.reason})") from err


class Writer:
    """Builds one packet; the mirror image of :class:`Reader`."""

    def __init__(self) -> None:
        self.buffer = bytearray()

    def __len__(self) -> int:
        return len(self.buffer)

    def u8(self, value: int) -> None:
        self.buffer += _I8.pack(value)

    def i16(self, value: int) -> None:
        self.buffer += _I16.pack(value)

    def u16(self, value: int) -> None:
        self.buffer += _U16.pack(value)

    def i32(self, value: int) -> None:
        self.buffer += _I32.pack(value)

    def u32(self, value: int) -> None:
        self.buffer += _U32.pack(value)

    def u64(self, value: int) -> None:
        self.buffer += _U64.pack(value)

    def f32(self, value: float) -> None:
        self.buffer += _F32.pack(value)

    def f64(self, value: float) -> None:
        self.buffer += _F64.pack(value)

    def vec3(self, value: Vec3) -> None:
        self.buffer += _VEC3.pack(*value)

    def quat(self, value: Quat) -> None:
        self.buffer += _QUAT.pack(*value)

    def raw(self, value: bytes) -> None:
        self.buffer += value

    def cstring(self, text: str) -> None:
        encoded = text.encode("utf-8")
        if b"\0" in encoded:
            raise ValueError(f"NatNet strings cannot hold NUL: {text!r}")
        self.buffer += encoded + b"\0"

    def fixed_string(self, text: str, size: int, tail: bytes = b"") -> None:
        body = text.encode("utf-8") + b"\0" + tail
        if len(body) > size or b"\0" in text.encode("utf-8"):
            raise ValueError(f"name {text!r} with {len(tail)}-byte tail does not fit {size} bytes")
        self.buffer += body.ljust(size, b"\0")

    def placeholder_i32(self) -> int:
        """Reserve an ``int32`` to be filled by :meth:`patch_i32`; returns its position."""
        at = len(self.buffer)
        self.i32(0)
        return at

    def patch_i32(self, at: int, value: int) -> None:
        _I32.pack_into(self.buffer, at, value)
