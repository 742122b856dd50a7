"""Minimal, fast MCAP (v0 spec) stream writer used by :class:`BagWriter`.

Why not ``mcap.writer.Writer``: its per-message path builds dataclasses and
writes field by field (~9 us/message); here a message is one ``struct.pack``
plus two bytearray appends. Layout written:

    magic, Header, {Schema, Channel (outside chunks, as soon as added)},
    {Chunk, MessageIndex...}*, Metadata*, DataEnd,
    summary: Schema*, Channel*, Statistics, ChunkIndex*, MetadataIndex*, SummaryOffset*,
    Footer, magic

Schemas and channels go to the data section directly (not into chunks), so a
file cut short still defines every channel whose messages survived.
"""

from __future__ import annotations

import struct
import zlib
from typing import BinaryIO

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_METADATA_INDEX = 0x0D
OP_SUMMARY_OFFSET = 0x0E
OP_DATA_END = 0x0F

_REC = struct.Struct("<BQ")
_MSG = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log_time, publish_time
_MSG_FIXED = 22
_IDX = struct.Struct("<QQ")
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


def _s(text: str) -> bytes:
    b = text.encode("utf-8")
    return _U32.pack(len(b)) + b


def _b(data: bytes) -> bytes:
    return _U32.pack(len(data)) + data


def _map(d: dict) -> bytes:
    body = b"".join(_s(k) + _s(v) for k, v in d.items())
    return _U32.pack(len(body)) + body


def record(op: int, body: bytes) -> bytes:
    return _REC.pack(op, len(body)) + body


class McapStreamWriter:
    """Append-only MCAP writer. Not thread-safe (the caller locks)."""

    def __init__(self, fh: BinaryIO, *, profile: str, library: str, compression: str = "zstd"):
        if compression not in ("", "zstd", "lz4"):
            raise ValueError(f"unsupported compression {compression!r}")
        self._fh = fh
        self.compression = compression
        if compression == "zstd":
            import zstandard

            self._compress = zstandard.ZstdCompressor(level=3, write_content_size=True).compress
        elif compression == "lz4":
            import lz4.frame

            self._compress = lz4.frame.compress
        else:
            self._compress = None
        self._pos = 0
        self._schemas: list[bytes] = []  # schema record bodies
        self._channels: list[bytes] = []  # channel record bodies
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._counts: dict[int, int] = {}
        self.message_count = 0
        self.metadata_count = 0
        self.start_time: "int | None" = None
        self.end_time: "int | None" = None
        # open chunk
        self._buf = bytearray()
        self._index: dict[int, bytearray] = {}
        self._cstart = 0
        self._cend = 0
        self._cmsgs = 0
        self._finished = False
        self._out(MAGIC + record(OP_HEADER, _s(profile) + _s(library)))

    def _out(self, data: bytes) -> None:
        self._fh.write(data)
        self._pos += len(data)

    @property
    def chunk_bytes(self) -> int:
        return len(self._buf)

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = len(self._schemas) + 1
        body = _U16.pack(sid) + _s(name) + _s(encoding) + _b(data)
        self._schemas.append(body)
        self._out(record(OP_SCHEMA, body))
        return sid

    def add_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict) -> int:
        cid = len(self._channels) + 1
        body = struct.pack("<HH", cid, schema_id) + _s(topic) + _s(message_encoding) + _map(metadata)
        self._channels.append(body)
        self._counts[cid] = 0
        self._out(record(OP_CHANNEL, body))
        return cid

    def add_message(self, channel_id: int, log_time: int, publish_time: int, data: bytes) -> None:
        buf = self._buf
        off = len(buf)
        buf += _MSG.pack(OP_MESSAGE, _MSG_FIXED + len(data), channel_id, 0, log_time, publish_time)
        buf += data
        idx = self._index.get(channel_id)
        if idx is None:
            idx = self._index[channel_id] = bytearray()
        idx += _IDX.pack(log_time, off)
        if self._cmsgs == 0:
            self._cstart = self._cend = log_time
        elif log_time < self._cstart:
            self._cstart = log_time
        elif log_time > self._cend:
            self._cend = log_time
        self._cmsgs += 1
        self._counts[channel_id] += 1

    def close_chunk(self) -> None:
        """Write the open chunk (if it has messages) and its message indexes."""
        if self._cmsgs == 0:
            return
        raw = bytes(self._buf)
        data = self._compress(raw) if self._compress is not None else raw
        body = b"".join((
            struct.pack("<QQQI", self._cstart, self._cend, len(raw), zlib.crc32(raw)),
            _s(self.compression),
            _U64.pack(len(data)),
            data,
        ))
        chunk_start = self._pos
        chunk_rec = record(OP_CHUNK, body)
        parts = [chunk_rec]
        pos = chunk_start + len(chunk_rec)
        offsets = []
        for cid in sorted(self._index):
            entries = self._index[cid]
            if not _sorted_index(entries):
                entries = _sort_index(entries)
            rec = record(OP_MESSAGE_INDEX, _U16.pack(cid) + _U32.pack(len(entries)) + bytes(entries))
            offsets.append(struct.pack("<HQ", cid, pos))
            parts.append(rec)
            pos += len(rec)
        index_len = pos - chunk_start - len(chunk_rec)
        self._out(b"".join(parts))
        off_map = b"".join(offsets)
        self._chunk_indexes.append(b"".join((
            struct.pack("<QQQQ", self._cstart, self._cend, chunk_start, len(chunk_rec)),
            _U32.pack(len(off_map)), off_map,
            _U64.pack(index_len),
            _s(self.compression),
            struct.pack("<QQ", len(data), len(raw)),
        )))
        if self.start_time is None or self._cstart < self.start_time:
            self.start_time = self._cstart
        if self.end_time is None or self._cend > self.end_time:
            self.end_time = self._cend
        self.message_count += self._cmsgs
        self._buf = bytearray()
        self._index = {}
        self._cmsgs = 0

    def add_metadata(self, name: str, metadata: dict) -> None:
        self.close_chunk()
        offset = self._pos
        rec = record(OP_METADATA, _s(name) + _map(metadata))
        self._out(rec)
        self._metadata_indexes.append(struct.pack("<QQ", offset, len(rec)) + _s(name))
        self.metadata_count += 1

    def finish(self) -> None:
        if self._finished:
            return
        self._finished = True
        self.close_chunk()
        self._out(record(OP_DATA_END, _U32.pack(0)))
        summary_start = self._pos
        groups: list[tuple[int, bytes]] = []

        def group(op: int, bodies: list[bytes]) -> None:
            if bodies:
                groups.append((op, b"".join(record(op, b) for b in bodies)))

        counts = b"".join(struct.pack("<HQ", cid, n) for cid, n in sorted(self._counts.items()))
        stats = struct.pack(
            "<QHIIIIQQ",
            self.message_count, len(self._schemas), len(self._channels), 0,
            self.metadata_count, len(self._chunk_indexes),
            self.start_time or 0, self.end_time or 0,
        ) + _U32.pack(len(counts)) + counts
        group(OP_SCHEMA, self._schemas)
        group(OP_CHANNEL, self._channels)
        group(OP_STATISTICS, [stats])
        group(OP_CHUNK_INDEX, self._chunk_indexes)
        group(OP_METADATA_INDEX, self._metadata_indexes)
        summary = bytearray()
        offsets = bytearray()
        pos = summary_start
        for op, blob in groups:
            offsets += record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, pos, len(blob)))
            summary += blob
            pos += len(blob)
        summary_offset_start = pos
        summary += offsets
        footer_head = _REC.pack(OP_FOOTER, 20) + struct.pack("<QQ", summary_start, summary_offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(bytes(summary)))
        self._out(bytes(summary) + footer_head + _U32.pack(crc) + MAGIC)


def _sorted_index(entries: bytearray) -> bool:
    prev = -1
    for (t, _o) in _IDX.iter_unpack(entries):
        if t < prev:
            return False
        prev = t
    return True


def _sort_index(entries: bytearray) -> bytearray:
    items = sorted(_IDX.iter_unpack(entries))
    out = bytearray()
    for t, o in items:
        out += _IDX.pack(t, o)
    return out
