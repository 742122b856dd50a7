"""Reader for rosbag2 MCAP bags (a bag directory or a bare .mcap file).

Messages are read by the ``mcap`` library's seeking reader (``iter_messages(log_time_order=True)``:
chunk indexes, decompression, CRCs, the log-time merge of chunks). A complete file is read through
its own summary. A file without a valid footer/summary (its writer was killed, or its disk filled
up) is scanned once with ``mcap.stream_reader.StreamReader``: every complete chunk whose CRC holds
is kept, a summary of them is rebuilt, and the same seeking reader reads through it
(``reader.recovered`` is set). ``BagReader(path, scan=True)`` scans even a complete file, skipping
corrupt chunks instead of failing on them (``fuzzy-irl bag recover``).

All failures raise :class:`~fuzzy_irl_ros.bagio.errors.BagError` subclasses, one line each.
"""

from __future__ import annotations

import dataclasses
import heapq
import logging
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, NamedTuple

import yaml
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, ChunkIndex, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.summary import Summary

from .errors import (
    BagDeserializeError,
    BagEmptyError,
    BagError,
    BagFormatError,
    BagNotFoundError,
    BagProfileError,
    BagSchemaError,
    BagTypeNotFoundError,
)
from .qos import load_yaml
from .schema import message_class, normalize_type_name, type_hash

__all__ = ["BagReader", "BagMessage", "DecodedMessage"]

log = logging.getLogger(__name__)

_MAGIC = b"\x89MCAP0\r\n"
_REC_HDR = struct.Struct("<BQ")
_FOOTER_RECORD = 9 + 20  # opcode, length, summary_start, summary_offset_start, summary_crc
# a Chunk record after its opcode: length, start, end, uncompressed size, uncompressed crc, compression length;
# then the compression name, the records' length and the records (its length field = 40 + name + records)
_CHUNK_HEAD = struct.Struct("<QQQQII")
_CHUNK_MIN = 1 + _CHUNK_HEAD.size + 8
#: topic of a channel whose Channel record was lost with a corrupt chunk: its messages are never yielded
_UNKNOWN_TOPIC = "\x00unknown"


class BagMessage(NamedTuple):
    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


class DecodedMessage(NamedTuple):
    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    msg: Any


@dataclass
class _ChannelInfo:
    id: int
    topic: str
    type_name: str
    metadata: dict
    count: int = 0


@dataclass
class _McapFile:
    path: Path
    size: int = 0
    profile: str = ""
    library: str = ""
    summary: "Summary | None" = None  # the file's own, or rebuilt by the scan
    channels: dict = field(default_factory=dict)  # id -> _ChannelInfo
    loose: list = field(default_factory=list)  # un-chunked messages found by the scan: (log, pub, cid, data)
    recovered: bool = False
    corrupt_chunks: int = 0
    rosbag2_metadata: "dict | None" = None
    schema_data: dict = field(default_factory=dict)  # schema name -> (encoding, data), for recovery
    end: int = 0  # end of the last complete record read by a scan (the whole file otherwise)
    magic_ok: bool = True  # False: a recovery scan read on past a damaged magic


class _MagicRestored:
    """A file seen with the MCAP magic in its first 8 bytes (a recovery scan read on past a damaged one)."""

    def __init__(self, f):
        self._f = f

    def read(self, n: int = -1) -> bytes:
        pos = self._f.tell()
        data = self._f.read(n)
        if pos < len(_MAGIC) and data:
            k = min(len(_MAGIC) - pos, len(data))
            data = _MAGIC[pos:pos + k] + data[k:]
        return data

    def seek(self, offset: int, whence: int = 0) -> int:
        return self._f.seek(offset, whence)

    def tell(self) -> int:
        return self._f.tell()


class _IndexedReader(SeekingReader):
    """The mcap library's seeking reader over a summary we already hold (read once, or rebuilt by the scan)."""

    def __init__(self, stream, summary: Summary, validate_crcs: bool):
        super().__init__(stream, validate_crcs=validate_crcs)
        self._known = summary

    def get_summary(self) -> Summary:
        return self._known


def _fmt(path, why: str) -> BagFormatError:
    return BagFormatError(path, why)


def _exc_text(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if len(text) > 200:
        text = text[:200] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _next_chunk(fd: int, start: int, size: int) -> "int | None":
    """Offset of the first record at or after ``start`` whose header is a self-consistent Chunk record (its
    fields add up to its length and it ends within the file), or None. Used to go on after a damaged record."""
    import mmap

    with mmap.mmap(fd, size, access=mmap.ACCESS_READ) as data:
        i = start
        while True:
            i = data.find(b"\x06", i, size - _CHUNK_MIN)
            if i < 0:
                return None
            length, _start, _end, _size, _crc, comp_len = _CHUNK_HEAD.unpack_from(data, i + 1)
            if comp_len in (0, 3, 4) and i + 9 + length <= size and i + _CHUNK_MIN + comp_len <= size:
                comp = bytes(data[i + 41:i + 41 + comp_len])
                (records_len,) = struct.unpack_from("<Q", data, i + 41 + comp_len)
                if comp in (b"", b"lz4", b"zstd") and length == 40 + comp_len + records_len:
                    return i
            i += 1


def _rosbag2_from(metadata: Metadata) -> "dict | None":
    try:
        if metadata.name == "rosbag2" and "serialized_metadata" in metadata.metadata:
            data = load_yaml(metadata.metadata["serialized_metadata"])
            if isinstance(data, dict):
                info = data.get("rosbag2_bagfile_information", data)
                return info if isinstance(info, dict) else None
    except Exception:  # metadata is informative only
        pass
    return None


def _load_yaml(path: Path) -> dict:
    try:
        data = load_yaml(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise _fmt(path, f"cannot parse metadata.yaml: {_exc_text(exc)}") from None
    except RecursionError:
        raise _fmt(path, "cannot parse metadata.yaml: nested too deeply") from None
    if not isinstance(data, dict) or not isinstance(data.get("rosbag2_bagfile_information"), dict):
        raise _fmt(path, "metadata.yaml has no rosbag2_bagfile_information mapping")
    return data["rosbag2_bagfile_information"]


class BagReader:
    """Read a rosbag2 MCAP bag: a bag directory (metadata.yaml, else its *.mcap) or a bare .mcap.

    Attributes: ``files`` (the .mcap paths), ``metadata`` (rosbag2_bagfile_information from
    metadata.yaml or the in-file ``rosbag2`` record, or None), ``recovered`` (True if any file
    had no valid footer/summary and was recovered by scanning), ``corrupt_chunks`` (chunks a scan
    skipped because they do not decode or fail their CRC).
    """

    def __init__(self, path: "str | os.PathLike[str]", *, validate_crcs: bool = True, scan: bool = False):
        self.path = Path(path)
        self.validate_crcs = validate_crcs
        self.metadata: "dict | None" = None
        self.metadata_path: "Path | None" = None
        self._files: list[_McapFile] = []
        self._class_cache: dict[str, Any] = {}
        try:
            exists, is_dir = self.path.exists(), self.path.is_dir()
        except OSError as exc:
            raise BagNotFoundError(self.path, f"cannot access: {exc.strerror or _exc_text(exc)}") from None
        if not exists:
            raise BagNotFoundError(self.path, "no such bag directory or .mcap file")
        paths = self._files_of_dir(self.path) if is_dir else [self.path]
        for p in paths:
            self._files.append(self._open_file(p, scan))
        if self.metadata is None:
            for f in self._files:
                if f.rosbag2_metadata is not None:
                    self.metadata = f.rosbag2_metadata
                    break
        if self.recovered:
            log.warning("%s: bag was not closed properly; recovered %d messages from complete chunks",
                        self.path, self.message_count)

    # ------------------------------------------------------------- opening
    def _files_of_dir(self, d: Path) -> list[Path]:
        meta = d / "metadata.yaml"
        if meta.is_file():
            info = _load_yaml(meta)
            self.metadata = info
            self.metadata_path = meta
            storage = info.get("storage_identifier", "mcap")
            if storage != "mcap":
                raise _fmt(meta, f"storage {str(storage)[:80]!r} not supported (only mcap)")
            rel = info.get("relative_file_paths")
            if not isinstance(rel, list) or not rel:
                raise _fmt(meta, "metadata.yaml lists no relative_file_paths")
            out = []
            for r in rel:
                if not isinstance(r, str) or not r or "\x00" in r:
                    raise _fmt(meta, f"relative_file_paths entry {str(r)[:80]!r} is not a file name")
                p = d / r
                if not p.is_file():
                    raise BagNotFoundError(p, "listed in metadata.yaml but missing")
                out.append(p)
            return out
        found = sorted(d.glob("*.mcap"), key=lambda p: (len(p.name), p.name))
        if not found:
            raise BagEmptyError(d, "bag directory has no metadata.yaml and no .mcap file")
        return found

    def _open_file(self, path: Path, scan: bool) -> _McapFile:
        mf = _McapFile(path=path)
        try:
            mf.size = path.stat().st_size
            with open(path, "rb") as f:
                self._check_header(mf, f, lenient=scan)
                state = self._read_summary(mf, f)
                if state is not True or scan:
                    # None: no valid footer/summary (writer killed) -> recovery
                    # False: valid footer but the summary lacks statistics/chunk indexes
                    mf.recovered = state is None
                    mf.channels.clear()
                    mf.schema_data.clear()
                    mf.summary = mf.rosbag2_metadata = None
                    self._scan(mf, f)
        except BagError:
            raise
        except OSError as exc:
            raise BagFormatError(path, f"cannot read: {exc.strerror or _exc_text(exc)}") from None
        except Exception as exc:  # any parse failure of a corrupt file
            raise _fmt(path, f"corrupt MCAP file ({_exc_text(exc)})") from None
        return mf

    def _check_header(self, mf: _McapFile, f, lenient: bool) -> None:
        """Magic, header record, profile ``ros2``. ``lenient`` (a scan for recovery): a damaged magic or header
        record is only a warning as long as a header record is where it belongs; a wrong profile never is."""
        if mf.size == 0:
            raise BagEmptyError(mf.path, "empty file (0 bytes)")
        magic = f.read(8)
        if mf.size < 8 + 9:
            raise _fmt(mf.path, "not an MCAP file (bad magic)" if magic != _MAGIC[:len(magic)]
                       else "truncated MCAP file: no header record")
        op, length = _REC_HDR.unpack(f.read(9))
        header_ok = op == Opcode.HEADER and 17 + length <= mf.size
        if magic != _MAGIC:
            if not (lenient and header_ok):
                raise _fmt(mf.path, "not an MCAP file (bad magic)")
            log.warning("%s: damaged magic, reading on from the header record", mf.path)
            mf.magic_ok = False
        if not header_ok:
            raise _fmt(mf.path, "corrupt MCAP file: first record is not a header")
        f.seek(8)
        try:
            header = next(StreamReader(f, skip_magic=True).records)
            mf.profile, mf.library = header.profile, header.library
        except Exception as exc:
            if not lenient:
                raise _fmt(mf.path, f"corrupt MCAP file: the header record does not parse ({_exc_text(exc)})") from None
            log.warning("%s: damaged header record (%s), reading on", mf.path, _exc_text(exc))
            mf.profile = "ros2"
        if mf.profile != "ros2":
            raise BagProfileError(mf.path, f"MCAP profile is {mf.profile[:80]!r}, not 'ros2'")
        mf.end = 17 + length  # the first record after the header

    def _read_summary(self, mf: _McapFile, f) -> "bool | None":
        """Use the footer+summary of a complete file (mcap seeking reader). None: no valid
        footer/summary (truncated); False: usable footer but not enough summary; True: done."""
        if mf.size < 8 + 17 + _FOOTER_RECORD + 8:
            return None
        f.seek(mf.size - 8)
        if f.read(8) != _MAGIC:
            return None  # no closing magic: cut short
        f.seek(0)
        try:
            reader = SeekingReader(f, validate_crcs=self.validate_crcs)
            summary = reader.get_summary()
        except Exception:
            return None  # no footer, or a summary that does not parse
        if summary is None:
            return False
        stats = summary.statistics
        if stats is None or not summary.chunk_indexes and stats.message_count > 0:
            return False
        for ci in summary.chunk_indexes:
            if ci.chunk_start_offset + ci.chunk_length > mf.size or any(
                    cid not in summary.channels for cid in ci.message_index_offsets):
                return None  # an index that points past the end or at no channel: rebuild it
        counts = stats.channel_message_counts
        for cid, ch in summary.channels.items():
            sch = summary.schemas.get(ch.schema_id)
            mf.channels[cid] = _ChannelInfo(cid, ch.topic, sch.name if sch is not None else "",
                                            dict(ch.metadata), counts.get(cid, 0))
        for sch in summary.schemas.values():
            mf.schema_data.setdefault(sch.name, (sch.encoding, bytes(sch.data)))
        mf.summary = summary
        if any(mi.name == "rosbag2" for mi in summary.metadata_indexes):
            try:
                for md in reader.iter_metadata():
                    got = _rosbag2_from(md)
                    if got is not None:
                        mf.rosbag2_metadata = got
            except Exception:  # metadata is informative only
                pass
        return True

    def _scan(self, mf: _McapFile, f) -> None:
        """Walk the data section once with the mcap StreamReader; keep every complete, valid chunk
        (and un-chunked message) and rebuild a summary of them."""
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        chunk_indexes: list[ChunkIndex] = []
        validate = self.validate_crcs

        def add_schema(rec: Schema) -> None:
            schemas.setdefault(rec.id, rec)
            mf.schema_data.setdefault(rec.name, (rec.encoding, bytes(rec.data)))

        def add_channel(rec: Channel) -> None:
            channels.setdefault(rec.id, rec)

        def count(cid: int, n: int = 1) -> None:
            info = mf.channels.get(cid)
            if info is None:
                info = mf.channels[cid] = _ChannelInfo(cid, _UNKNOWN_TOPIC, "", {})
            info.count += n

        fd = f.fileno()
        pos = mf.end  # after the header (checked by _check_header)
        in_summary = False
        while True:
            mf.end = pos  # end of the last complete record read: start of the next one
            hdr = os.pread(fd, 9, pos)
            if len(hdr) < 9:
                break  # cut short (or exactly at the end)
            op, length = _REC_HDR.unpack(hdr)
            if pos + 9 + length > mf.size:
                # a record cut off by a crash, or a damaged record header: go on at the next intact chunk
                nxt = None if in_summary else _next_chunk(fd, pos + 1, mf.size)
                if nxt is None:
                    break
                self._skip(mf, pos, nxt, "damaged record header")
                pos = nxt
                continue
            if (op, length) == (Opcode.FOOTER, 20):
                break
            if (op, length) == (Opcode.DATA_END, 4):
                in_summary = True  # what follows repeats the schemas and channels: definitions a bad chunk lost
            f.seek(pos)
            try:
                rec = next(StreamReader(f, skip_magic=True, emit_chunks=True, validate_crcs=False).records)
            except StopIteration:
                break
            except Exception as exc:  # a record that does not parse: skip it, its length field told where it ends
                if not in_summary:  # (a damaged index in the summary loses no message)
                    self._skip(mf, pos, pos + 9 + length, _exc_text(exc))
                pos += 9 + length
                continue
            pos += 9 + length
            if in_summary and not isinstance(rec, (Schema, Channel)):
                continue
            if isinstance(rec, Schema):
                add_schema(rec)
            elif isinstance(rec, Channel):
                add_channel(rec)
            elif isinstance(rec, Metadata):
                got = _rosbag2_from(rec)
                if got is not None:
                    mf.rosbag2_metadata = got
            elif isinstance(rec, Message):
                mf.loose.append((rec.log_time, rec.publish_time, rec.channel_id, bytes(rec.data)))
                count(rec.channel_id)
            elif isinstance(rec, Chunk):
                try:
                    recs = breakup_chunk(rec, validate_crc=validate)
                except Exception as exc:
                    self._skip(mf, pos - 9 - length, pos, f"corrupt chunk: {_exc_text(exc)}")
                    continue
                counts: dict[int, int] = {}
                start = end = None
                for r in recs:
                    if isinstance(r, Schema):
                        add_schema(r)
                    elif isinstance(r, Channel):
                        add_channel(r)
                    elif isinstance(r, Message):
                        lt = r.log_time
                        counts[r.channel_id] = counts.get(r.channel_id, 0) + 1
                        start = lt if start is None or lt < start else start
                        end = lt if end is None or lt > end else end
                if counts:
                    for cid, n in counts.items():
                        count(cid, n)
                    # message_index_offsets left empty: the reader then looks into the chunk for every topic
                    chunk_indexes.append(ChunkIndex(
                        message_start_time=start, message_end_time=end, chunk_start_offset=pos - 9 - length,
                        chunk_length=9 + length, message_index_offsets={}, message_index_length=0,
                        compression=rec.compression, compressed_size=len(rec.data),
                        uncompressed_size=rec.uncompressed_size))
            elif isinstance(rec, (DataEnd, Footer)):
                break
        mf.loose.sort(key=lambda m: m[0])
        summary = Summary()
        summary.schemas = dict(schemas)
        for cid, info in mf.channels.items():
            ch = channels.get(cid)
            if ch is None:  # its Channel record was in a chunk that did not survive
                ch = Channel(id=cid, topic=_UNKNOWN_TOPIC, message_encoding="", metadata={}, schema_id=0)
            elif ch.schema_id not in schemas:
                ch = dataclasses.replace(ch, schema_id=0)
            summary.channels[cid] = ch
            sch = schemas.get(ch.schema_id)
            info.topic, info.type_name, info.metadata = ch.topic, sch.name if sch else "", dict(ch.metadata)
        for cid, ch in channels.items():  # channels without surviving messages: still part of the bag
            if cid not in mf.channels:
                sch = schemas.get(ch.schema_id)
                mf.channels[cid] = _ChannelInfo(cid, ch.topic, sch.name if sch else "", dict(ch.metadata))
                summary.channels[cid] = ch if sch else dataclasses.replace(ch, schema_id=0)
        summary.chunk_indexes = chunk_indexes
        mf.summary = summary
        for cid in [c for c, info in mf.channels.items() if info.topic == _UNKNOWN_TOPIC]:
            lost = mf.channels.pop(cid)
            log.warning("%s: %d messages on channel %d skipped: its definition was lost", mf.path, lost.count, cid)

    @staticmethod
    def _skip(mf: _McapFile, start: int, end: int, why: str) -> None:
        mf.corrupt_chunks += 1
        log.warning("%s: skipping bytes %d..%d (%s)", mf.path, start, end, why)

    # ---------------------------------------------------------- properties
    @property
    def files(self) -> list[Path]:
        return [f.path for f in self._files]

    @property
    def recovered(self) -> bool:
        return any(f.recovered for f in self._files)

    @property
    def corrupt_chunks(self) -> int:
        return sum(f.corrupt_chunks for f in self._files)

    @property
    def unread_bytes(self) -> int:
        """Bytes after the last complete record of files that a scan read (a chunk cut off by a crash)."""
        return sum(f.size - f.end for f in self._files if f.recovered)

    @property
    def message_count(self) -> int:
        return sum(c.count for f in self._files for c in f.channels.values())

    def _where(self) -> Path:
        return self._files[0].path if len(self._files) == 1 else self.path

    def topics(self) -> dict[str, tuple[str, int]]:
        """``{topic: (type_name, message_count)}``."""
        out: dict[str, tuple[str, int]] = {}
        for f in self._files:
            for ch in f.channels.values():
                if ch.topic in out:
                    t, c = out[ch.topic]
                    out[ch.topic] = (t or ch.type_name, c + ch.count)
                else:
                    out[ch.topic] = (ch.type_name, ch.count)
        return out

    def topic_metadata(self, topic: str) -> dict:
        """Channel metadata (``offered_qos_profiles``, ``topic_type_hash``) of ``topic``."""
        for f in self._files:
            for ch in f.channels.values():
                if ch.topic == topic:
                    return dict(ch.metadata)
        raise BagSchemaError(self._where(), f"topic {topic} not in bag", topic=topic)

    def schema_data(self, type_name: str) -> "tuple[str, bytes] | None":
        """``(encoding, data)`` of the schema the bag itself holds for ``type_name`` (None if it has none)."""
        for f in self._files:
            if type_name in f.schema_data:
                return f.schema_data[type_name]
        return None

    def _times(self) -> list[int]:
        out = []
        for f in self._files:
            if f.summary is not None:
                for ci in f.summary.chunk_indexes:
                    out += (ci.message_start_time, ci.message_end_time)
            if f.loose:
                out += (f.loose[0][0], f.loose[-1][0])
        return out

    @property
    def start_time_ns(self) -> "int | None":
        times = self._times()
        return min(times) if times else None

    @property
    def end_time_ns(self) -> "int | None":
        times = self._times()
        return max(times) if times else None

    # ------------------------------------------------------------- checks
    def require(self, spec, type_name=None) -> "BagReader":
        """Check topics and their types: ``require({"/pose": "geometry_msgs/msg/PoseStamped"})``
        or ``require("/pose", "geometry_msgs/msg/PoseStamped")``. Values may be ``pkg/Type``
        or message classes. When both the bag and the installed package have a type hash,
        they must match too. Raises BagSchemaError naming topic, expected and found type."""
        if isinstance(spec, str):
            if type_name is None:
                raise TypeError("require(topic, type_name) needs a type name")
            spec = {spec: type_name}
        topics = self.topics()
        where = self._where()
        for topic, want in spec.items():
            expected = normalize_type_name(want)
            if topic not in topics:
                raise BagSchemaError(
                    where, f"topic {topic} not in bag (expected type {expected})",
                    topic=topic, expected=expected, found=None)
            found = topics[topic][0]
            try:
                found_c = normalize_type_name(found)
            except BagError:
                found_c = found
            if found_c != expected:
                raise BagSchemaError(
                    where, f"topic {topic}: expected type {expected}, found {found or '(no schema)'}",
                    topic=topic, expected=expected, found=found)
            have = self.topic_metadata(topic).get("topic_type_hash")
            if have:
                try:
                    installed = type_hash(expected)
                except BagTypeNotFoundError:
                    installed = None
                if installed and installed != have:
                    raise BagSchemaError(
                        where,
                        f"topic {topic}: type {expected} in bag has hash {have}, installed definition has {installed}",
                        topic=topic, expected=expected, found=found)
        return self

    # ----------------------------------------------------------- messages
    def messages(self, topics: "Iterable[str] | str | None" = None) -> Iterator[BagMessage]:
        """Yield BagMessage(topic, type_name, log_time_ns, publish_time_ns, data) in log-time order."""
        if isinstance(topics, str):
            topics = [topics]
        wanted = None if topics is None else set(topics)
        iters = [self._iter_file(f, wanted) for f in self._files]
        if len(iters) == 1:
            return iters[0]
        return heapq.merge(*iters, key=lambda m: m.log_time_ns)

    def __iter__(self) -> Iterator[BagMessage]:
        return self.messages()

    def _iter_file(self, mf: _McapFile, wanted: "set[str] | None") -> Iterator[BagMessage]:
        chan = {cid: (c.topic, c.type_name) for cid, c in mf.channels.items()
                if wanted is None or c.topic in wanted}
        if not chan:
            return
        names = frozenset(t for t, _ in chan.values())
        path = mf.path
        try:
            f = open(path, "rb")
        except OSError as exc:
            raise BagNotFoundError(path, f"cannot open: {exc.strerror or exc}") from None
        try:
            with f:
                chunked = iter(())
                if mf.summary is not None and mf.summary.chunk_indexes:
                    reader = _IndexedReader(f if mf.magic_ok else _MagicRestored(f), mf.summary, self.validate_crcs)
                    chunked = ((m.log_time, m.publish_time, m.channel_id, m.data)
                               for _s, _c, m in reader.iter_messages(topics=names, log_time_order=True))
                loose = (m for m in mf.loose if m[2] in chan)
                items = heapq.merge(chunked, loose, key=lambda m: m[0]) if mf.loose else chunked
                for lt, pt, cid, data in items:
                    t, ty = chan[cid]
                    yield BagMessage(t, ty, lt, pt, data)
        except BagError:
            raise
        except Exception as exc:
            raise _fmt(path, f"corrupt MCAP data ({_exc_text(exc)})") from None

    def read_messages(self, topics: "Iterable[str] | str | None" = None) -> Iterator[DecodedMessage]:
        """Like :meth:`messages`, deserialized with rclpy: DecodedMessage(topic, type_name,
        log_time_ns, publish_time_ns, msg)."""
        from rclpy.serialization import deserialize_message

        cache = self._class_cache
        where = self._where()
        for m in self.messages(topics):
            cls = cache.get(m.type_name)
            if cls is None:
                try:
                    cls = message_class(m.type_name)
                except BagTypeNotFoundError as exc:
                    raise BagTypeNotFoundError(m.type_name, f"topic {m.topic}: {exc.reason}", path=where) from None
                cache[m.type_name] = cls
            try:
                msg = deserialize_message(m.data, cls)
            except Exception as exc:
                raise BagDeserializeError(
                    where,
                    f"topic {m.topic} ({m.type_name}) message at log time {m.log_time_ns} "
                    f"fails to deserialize: {_exc_text(exc)}",
                ) from None
            yield DecodedMessage(m.topic, m.type_name, m.log_time_ns, m.publish_time_ns, msg)

    # -------------------------------------------------------------- misc
    def close(self) -> None:
        """Nothing is held open between calls; provided for symmetry."""

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        flag = " recovered" if self.recovered else ""
        return f"<BagReader {self.path} topics={len(self.topics())} messages={self.message_count}{flag}>"
