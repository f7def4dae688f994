"""The complete records at the start of an MCAP chunk that a crash or a copy cut short.

A chunk is one compressed block of records (schemas, channels, messages), written whole; a file
cut inside one has no valid chunk there, and ``mcap``'s readers give up on it. But zstd and lz4
decompress a cut stream up to its last complete block (128 kB of records for zstd), and the
records in that prefix are intact: a cut removes bytes, it does not change them. Only a chunk
that runs past the end of the file is read this way; a whole chunk that fails its CRC is damaged,
and nothing of it is kept.
"""

from __future__ import annotations

import struct
from io import BytesIO
from typing import BinaryIO

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, McapRecord, Message, Schema

_RECORD = struct.Struct("<BQ")  # opcode, length
_CHUNK_FIXED = struct.Struct("<QQQII")  # start and end time, uncompressed size, crc, name length
_U64 = struct.Struct("<Q")


def cut_chunk_records(f: BinaryIO, at: int) -> list[McapRecord]:
    """The records of the cut chunk at offset ``at`` of ``f`` that can be read whole; ``[]`` when
    no chunk starts there or the chunk is not cut (it ends within the file)."""
    size = f.seek(0, 2)
    f.seek(at)
    head = f.read(_RECORD.size + _CHUNK_FIXED.size)
    if len(head) < _RECORD.size + _CHUNK_FIXED.size:
        return []
    opcode, length = _RECORD.unpack_from(head)
    if opcode != Opcode.CHUNK or at + _RECORD.size + length <= size:
        return []
    _, _, uncompressed_size, _, n_name = _CHUNK_FIXED.unpack_from(head, _RECORD.size)
    rest = f.read()  # less than the chunk's length: the chunk runs past the end of the file
    compression = rest[:n_name].decode(errors="replace")
    return _records(_decompress_prefix(compression, rest[n_name + _U64.size :], uncompressed_size))


def _decompress_prefix(compression: str, data: bytes, size: int) -> bytes:
    try:
        if compression == "zstd":
            return bytes(zstandard.ZstdDecompressor().decompressobj().decompress(data))[:size]
        if compression == "lz4":
            import lz4.frame  # the mcap library's optional dependency, as there

            return bytes(lz4.frame.LZ4FrameDecompressor().decompress(data))[:size]
    except (zstandard.ZstdError, RuntimeError):  # lz4 raises RuntimeError on a bad frame
        return b""
    return data[:size] if compression == "" else b""


def _records(data: bytes) -> list[McapRecord]:
    """The whole schema, channel and message records at the start of ``data``."""
    out: list[McapRecord] = []
    pos = 0
    while pos + _RECORD.size <= len(data):
        opcode, length = _RECORD.unpack_from(data, pos)
        body = data[pos + _RECORD.size : pos + _RECORD.size + length]
        if len(body) < length:
            break
        stream = ReadDataStream(BytesIO(body))
        try:
            if opcode == Opcode.SCHEMA:
                out.append(Schema.read(stream))
            elif opcode == Opcode.CHANNEL:
                out.append(Channel.read(stream))
            elif opcode == Opcode.MESSAGE:
                out.append(Message.read(stream, length))
        except Exception:  # a record that does not parse: what follows cannot be trusted either
            break
        pos += _RECORD.size + length
    return out
