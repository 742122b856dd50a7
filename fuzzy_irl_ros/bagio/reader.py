"""Reader for rosbag2 MCAP bags (a bag directory or a bare .mcap file).

Parsing is done by the ``mcap`` library. Complete files are read through
their summary (``mcap.reader.make_reader``: header, summary, chunk indexes,
statistics, metadata). A file without a valid footer/summary (writer killed)
is scanned with ``mcap.stream_reader.StreamReader`` (``emit_chunks=True``);
every complete, valid chunk is recovered and ``reader.recovered`` is set.
Chunks are decoded with ``mcap.records.Chunk`` and ``breakup_chunk`` and
yielded in log-time order.
All failures raise :class:`~fuzzy_irl_ros.bagio.errors.BagError` subclasses.
"""

from __future__ import annotations

import heapq
import logging
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, NamedTuple

import yaml
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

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
from .schema import message_class, normalize_type_name, type_hash

__all__ = ["BagReader", "BagMessage", "DecodedMessage"]

log = logging.getLogger(__name__)

_MAGIC = b"\x89MCAP0\r\n"
_REC_HDR = struct.Struct("<BQ")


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
class _ChunkRef:
    offset: int  # file offset of the record (opcode byte)
    start: int
    end: int
    channels: "frozenset[int] | None" = None  # None: unknown
    loose: "tuple | None" = None  # an un-chunked message: (channel_id, log, pub, data)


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
    channels: dict = field(default_factory=dict)  # id -> _ChannelInfo
    chunks: list = field(default_factory=list)  # _ChunkRef
    recovered: bool = False
    corrupt_chunks: int = 0
    rosbag2_metadata: "dict | None" = None


def _fmt(path, why: str) -> BagFormatError:
    return BagFormatError(path, why)


def _exc_text(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _read_chunk(f, offset: int, size: int) -> Chunk:
    """The Chunk record at file ``offset`` (parsed by the mcap library)."""
    f.seek(offset)
    hdr = f.read(9)
    if len(hdr) < 9:
        raise ValueError(f"chunk at offset {offset} cut off")
    op, length = _REC_HDR.unpack(hdr)
    if op != Opcode.CHUNK:
        raise ValueError(f"no chunk record at offset {offset}")
    if offset + 9 + length > size:
        raise ValueError(f"chunk at offset {offset} cut off")
    return Chunk.read(ReadDataStream(f))


def _chunk_records(chunk: Chunk, validate: bool) -> list:
    """The Schema/Channel/Message records of a chunk (mcap library); raises on a bad chunk."""
    return breakup_chunk(chunk, validate_crc=validate)


def _rosbag2_from(metadata: Metadata) -> "dict | None":
    try:
        if metadata.name == "rosbag2" and "serialized_metadata" in metadata.metadata:
            data = yaml.safe_load(metadata.metadata["serialized_metadata"])
            if isinstance(data, dict):
                return data.get("rosbag2_bagfile_information", data)
    except Exception:  # metadata is informative only
        pass
    return None


def _load_yaml(path: Path) -> dict:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise _fmt(path, f"cannot parse metadata.yaml: {_exc_text(exc)}") from None
    if not isinstance(data, dict) or not isinstance(data.get("rosbag2_bagfile_information"), dict):
        raise _fmt(path, "metadata.yaml has no rosbag2_bagfile_information mapping")
    return data["rosbag2_bagfile_information"]


class BagReader:
    """Read a rosbag2 MCAP bag: a bag directory (metadata.yaml, else its *.mcap) or a bare .mcap.

    Attributes: ``files`` (the .mcap paths), ``metadata`` (rosbag2_bagfile_information from
    metadata.yaml or the in-file ``rosbag2`` record, or None), ``recovered`` (True if any file
    had no valid footer/summary and was recovered by scanning), ``corrupt_chunks``.
    """

    def __init__(self, path: "str | os.PathLike[str]", *, validate_crcs: bool = True):
        self.path = Path(path)
        self.validate_crcs = validate_crcs
        self.metadata: "dict | None" = None
        self.metadata_path: "Path | None" = None
        self._files: list[_McapFile] = []
        self._class_cache: dict[str, Any] = {}
        if not self.path.exists():
            raise BagNotFoundError(self.path, "no such bag directory or .mcap file")
        if self.path.is_dir():
            paths = self._files_of_dir(self.path)
        else:
            paths = [self.path]
        for p in paths:
            self._files.append(self._open_file(p))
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
                raise _fmt(meta, f"storage {storage!r} not supported (only mcap)")
            rel = info.get("relative_file_paths") or []
            if not isinstance(rel, list) or not rel:
                raise _fmt(meta, "metadata.yaml lists no relative_file_paths")
            out = []
            for r in rel:
                p = d / str(r)
                if not p.is_file():
                    raise BagNotFoundError(p, "listed in metadata.yaml but missing")
                out.append(p)
            return out
        found = sorted(d.glob("*.mcap"), key=lambda p: (len(p.name), p.name))
        if not found:
            raise BagEmptyError(d, "bag directory has no metadata.yaml and no .mcap file")
        return found

    def _open_file(self, path: Path) -> _McapFile:
        mf = _McapFile(path=path)
        try:
            mf.size = path.stat().st_size
            with open(path, "rb") as f:
                reader = self._scan_header(mf, f)
                state = self._read_summary(mf, f, reader)
                if state is not True:
                    # None: no valid footer/summary (writer killed) -> recovery
                    # False: valid footer but summary lacks statistics/chunk indexes
                    mf.recovered = state is None
                    mf.channels.clear()
                    mf.chunks.clear()
                    mf.rosbag2_metadata = None
                    self._scan(mf, f)
        except BagError:
            raise
        except OSError as exc:
            raise BagFormatError(path, f"cannot read: {exc.strerror or _exc_text(exc)}") from None
        except Exception as exc:  # any parse failure of a corrupt file
            raise _fmt(path, f"corrupt MCAP file ({_exc_text(exc)})") from None
        return mf

    def _scan_header(self, mf: _McapFile, f):
        if mf.size == 0:
            raise BagEmptyError(mf.path, "empty file (0 bytes)")
        try:
            reader = make_reader(f, validate_crcs=self.validate_crcs)
        except Exception:  # InvalidMagic, or fewer than 8 bytes
            raise _fmt(mf.path, "not an MCAP file (bad magic)") from None
        if mf.size < 8 + 9:
            raise _fmt(mf.path, "truncated MCAP file: no header record")
        f.seek(8)
        op, length = _REC_HDR.unpack(f.read(9))
        if op != Opcode.HEADER or 17 + length > mf.size:
            raise _fmt(mf.path, "corrupt MCAP file: first record is not a header")
        header = reader.get_header()
        mf.profile, mf.library = header.profile, header.library
        if mf.profile != "ros2":
            raise BagProfileError(mf.path, f"MCAP profile is {mf.profile!r}, not 'ros2'")
        return reader

    def _read_summary(self, mf: _McapFile, f, reader) -> "bool | None":
        """Use the footer+summary of a complete file (mcap seeking reader). None: no valid
        footer/summary (truncated); False: usable footer but not enough summary; True: done."""
        if mf.size < 8 + 17 + 9 + 20 + 8:
            return None
        f.seek(mf.size - 8)
        if f.read(8) != _MAGIC:
            return None  # no closing magic: cut short
        try:
            summary = reader.get_summary()
        except Exception:
            return None  # no footer, or a summary that does not parse
        if summary is None:
            return False
        stats = summary.statistics
        if stats is None or not summary.chunk_indexes and stats.message_count > 0:
            return False
        counts = stats.channel_message_counts
        for cid, ch in summary.channels.items():
            sch = summary.schemas.get(ch.schema_id)
            tname = sch.name if sch is not None else ""
            mf.channels[cid] = _ChannelInfo(cid, ch.topic, tname, dict(ch.metadata), counts.get(cid, 0))
        for ci in summary.chunk_indexes:
            ids = frozenset(ci.message_index_offsets)
            mf.chunks.append(_ChunkRef(ci.chunk_start_offset, ci.message_start_time,
                                       ci.message_end_time, ids if ids else None))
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
        """Walk the data section with the mcap StreamReader; keep every complete, valid chunk."""
        schemas: dict[int, str] = {}
        pending: dict[int, int] = {}  # channels whose schema comes later (unusual)
        validate = self.validate_crcs

        def add_schema(rec: Schema) -> None:
            schemas[rec.id] = rec.name

        def add_channel(rec: Channel) -> None:
            if rec.id not in mf.channels:
                mf.channels[rec.id] = _ChannelInfo(rec.id, rec.topic, schemas.get(rec.schema_id, ""),
                                                   dict(rec.metadata))
                if rec.schema_id not in schemas:
                    pending[rec.id] = rec.schema_id

        f.seek(0)
        records = StreamReader(f, emit_chunks=True, validate_crcs=False).records
        next(records)  # magic + header (checked by _scan_header)
        fd = f.fileno()
        while True:
            pos = f.tell()  # end of the last record read: start of the next one
            hdr = os.pread(fd, 9, pos)
            if len(hdr) < 9:
                break  # truncated (or exactly at EOF)
            op, length = _REC_HDR.unpack(hdr)
            if pos + 9 + length > mf.size:
                break  # record cut off by the crash
            if op in (Opcode.DATA_END, Opcode.FOOTER):
                break
            try:
                rec = next(records)
            except StopIteration:
                break
            if isinstance(rec, Schema):
                add_schema(rec)
            elif isinstance(rec, Channel):
                add_channel(rec)
            elif isinstance(rec, Metadata):
                got = _rosbag2_from(rec)
                if got is not None:
                    mf.rosbag2_metadata = got
            elif isinstance(rec, Message):
                cid, lt = rec.channel_id, rec.log_time
                mf.chunks.append(_ChunkRef(pos, lt, lt, frozenset((cid,)),
                                           (cid, lt, rec.publish_time, bytes(rec.data))))
                if cid in mf.channels:
                    mf.channels[cid].count += 1
            elif isinstance(rec, Chunk):
                try:
                    recs = _chunk_records(rec, validate)
                except Exception as exc:
                    mf.corrupt_chunks += 1
                    log.warning("%s: skipping corrupt chunk at offset %d (%s)", mf.path, pos, _exc_text(exc))
                    continue
                ids = set()
                start = end = None
                counts: dict[int, int] = {}
                for r in recs:
                    if isinstance(r, Schema):
                        add_schema(r)
                    elif isinstance(r, Channel):
                        add_channel(r)
                    elif isinstance(r, Message):
                        cid, lt = r.channel_id, r.log_time
                        ids.add(cid)
                        counts[cid] = counts.get(cid, 0) + 1
                        start = lt if start is None or lt < start else start
                        end = lt if end is None or lt > end else end
                if ids:
                    mf.chunks.append(_ChunkRef(pos, start, end, frozenset(ids)))
                    for cid, c in counts.items():
                        if cid in mf.channels:
                            mf.channels[cid].count += c
            elif isinstance(rec, (DataEnd, Footer)):
                break
        for cid, sid in pending.items():
            if sid in schemas and not mf.channels[cid].type_name:
                mf.channels[cid].type_name = schemas[sid]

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

    @property
    def start_time_ns(self) -> "int | None":
        times = [c.start for f in self._files for c in f.chunks]
        return min(times) if times else None

    @property
    def end_time_ns(self) -> "int | None":
        times = [c.end for f in self._files for c in f.chunks]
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
        ids = frozenset(chan)
        refs = [c for c in mf.chunks if c.channels is None or (c.channels & ids)]
        refs.sort(key=lambda c: (c.start, c.offset))
        recovered = mf.recovered
        validate = self.validate_crcs
        path = mf.path
        size = mf.size
        try:
            f = open(path, "rb")
        except OSError as exc:
            raise BagNotFoundError(path, f"cannot open: {exc.strerror or exc}") from None

        def load(ref: _ChunkRef) -> list:
            if ref.loose is not None:
                cid, lt, pt, data = ref.loose
                return [(lt, pt, cid, data)] if cid in chan else []
            chunk = _read_chunk(f, ref.offset, size)
            out = []
            for rec in _chunk_records(chunk, validate):
                if type(rec) is Message:
                    cid = rec.channel_id
                    if cid in chan:
                        out.append((rec.log_time, rec.publish_time, cid, rec.data))
                    elif cid not in mf.channels and not recovered:
                        raise ValueError(f"message on unknown channel {cid}")
            return out

        def make(item) -> BagMessage:
            lt, pt, cid, data = item
            t, ty = chan[cid]
            return BagMessage(t, ty, lt, pt, data)

        try:
            with f:
                heap: list = []
                seq = 0
                i, n = 0, len(refs)
                while i < n or heap:
                    if not heap:
                        items = load(refs[i])
                        i += 1
                        if not items:
                            continue
                        ordered = all(items[k][0] <= items[k + 1][0] for k in range(len(items) - 1))
                        last = items[-1][0] if ordered else None
                        if ordered and (i >= n or refs[i].start >= last):
                            for it in items:
                                yield make(it)
                            continue
                        for it in items:
                            heapq.heappush(heap, (it[0], seq, it))
                            seq += 1
                        continue
                    while i < n and refs[i].start <= heap[0][0]:
                        for it in load(refs[i]):
                            heapq.heappush(heap, (it[0], seq, it))
                            seq += 1
                        i += 1
                    yield make(heapq.heappop(heap)[2])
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
