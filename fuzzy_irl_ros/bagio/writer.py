"""rosbag2-compatible (Jazzy, mcap storage) bag writer in pure Python.

Writes a bag directory ``<path>/`` holding ``<name>_0.mcap`` and, on close,
``metadata.yaml`` (``rosbag2_bagfile_information`` version 9). The .mcap file
is chunked with message indexes, has header profile ``ros2``, channels carry
``offered_qos_profiles`` and ``topic_type_hash``, and a ``rosbag2`` metadata
record holds the serialized bag metadata, so the bare .mcap reads too.

The MCAP encoding is done by the ``mcap`` library (``mcap.writer.Writer``:
profile ``ros2``, chunked, zstd/lz4/none, message indexes, statistics, summary
with repeated schemas/channels, summary offsets, CRCs). The library closes a
chunk when its uncompressed size exceeds ``chunk_size``; this writer then
hands it to the OS at once, whole (the library writes into a buffer of ours, so
the file only ever grows by complete records). ``flush_interval_s`` closes the
open chunk on the next write after that many seconds (the library's public
``flush()``). Crash-loss bound: a writer killed without ``close()`` loses the
open chunk, i.e. at most ``chunk_size`` bytes of (uncompressed) messages, or the
messages of the last ``flush_interval_s`` seconds, whichever is less.
:class:`~fuzzy_irl_ros.bagio.reader.BagReader` recovers every complete chunk.

When the OS refuses a write (disk full, file size limit, read-only file system,
I/O error) the writer cuts the file back to its last complete record, stops
(``failed`` is set; every later write raises) and raises :class:`BagWriteError`
once, naming the file, the reason and what the file keeps. That file is a valid
MCAP prefix without a summary, like the file of a killed writer: BagReader reads
it, ``fuzzy-irl bag recover`` writes a closed copy. No metadata.yaml is written
for it.

The library writes Schema/Channel records inside the chunk that holds the
channel's first messages (and again in the summary), so every complete chunk
of a cut file is preceded by (or contains) the definitions of its channels.
A topic that was added but whose first chunk never got written is absent
from a recovered file (it had no surviving messages either).
"""

from __future__ import annotations

import atexit
import operator
import os
import threading
import time
import weakref
from pathlib import Path
from typing import Any

import yaml

from mcap.exceptions import UnsupportedCompressionError
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, IndexType, Writer

from .errors import BagError, BagTypeNotFoundError, BagWriteError
from .qos import default_qos, normalize_qos
from .schema import normalize_type_name, schema_text, type_hash

__all__ = ["BagWriter", "default_qos", "normalize_qos", "ROS_DISTRO"]

ROS_DISTRO = "jazzy"
METADATA_VERSION = 9
_U64_MAX = (1 << 64) - 1
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "": CompressionType.NONE}
LIBRARY = f"fuzzy_irl_ros.bagio; {LIBRARY_IDENTIFIER}"
def _dump_yaml(data) -> str:
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False)


def _make_atexit(ref):
    def _close_at_exit():
        writer = ref()
        if writer is not None:
            writer.close()

    return _close_at_exit


class _ChunkFile:
    """The .mcap file as the mcap Writer sees it: the library's records collect in
    a buffer and reach the (unbuffered) file only on :meth:`flush`, which the
    writer calls right after the library completed a chunk, so the file grows by
    whole records. ``tell()`` is a byte counter, so the writer can see cheaply
    after each message whether the library has just written a chunk; ``good``
    is the file size after the last flush the OS accepted whole (a record boundary)."""

    __slots__ = ("fd", "pos", "written", "good", "_buf")

    def __init__(self, fd: int):
        self.fd = fd
        self.pos = self.written = self.good = 0
        self._buf = bytearray()

    def write(self, data) -> int:
        self._buf += data
        self.pos += len(data)
        return len(data)

    def tell(self) -> int:
        return self.pos

    def flush(self) -> None:
        data, done = bytes(self._buf), 0
        self._buf.clear()
        try:
            while done < len(data):
                done += os.write(self.fd, data[done:] if done else data)
        finally:
            self.written += done
        self.good = self.written

    def cut_back(self) -> None:
        """Drop what the OS took after the last whole flush (a partly written record) and the buffer."""
        self._buf.clear()
        os.ftruncate(self.fd, self.good)
        self.written = self.good


class _Topic:
    __slots__ = ("name", "type_name", "channel_id", "qos", "type_hash", "count")

    def __init__(self, name, type_name, channel_id, qos: list, thash):
        self.name = name
        self.type_name = type_name
        self.channel_id = channel_id
        self.qos = qos  # offered QoS profiles, one per publisher
        self.type_hash = thash
        self.count = 0


def _profiles(qos) -> list[dict]:
    """The offered QoS profiles: one profile (None = the default) or a list of them (one per publisher)."""
    if isinstance(qos, (list, tuple)):
        return [normalize_qos(q) for q in qos]
    return [normalize_qos(qos)]


def _os_reason(exc: OSError) -> str:
    import errno

    name = errno.errorcode.get(exc.errno or 0, "")
    text = exc.strerror or str(exc)
    return f"{text} ({name})" if name else text


class BagWriter:
    """Write a rosbag2 (Jazzy) MCAP bag directory.

    >>> with BagWriter("/tmp/run1") as bag:               # doctest: +SKIP
    ...     bag.add_topic("/chatter", "std_msgs/msg/String")
    ...     bag.write("/chatter", cdr_bytes, log_time_ns)
    """

    def __init__(
        self,
        path: "str | os.PathLike[str]",
        *,
        chunk_size: int = 64 * 1024,
        compression: "str | None" = "zstd",
        flush_interval_s: "float | None" = 1.0,
        overwrite: bool = False,
    ):
        self.path = Path(path)
        name = self.path.name or self.path.resolve().name
        self.mcap_path = self.path / f"{name}_0.mcap"
        self.metadata_path = self.path / "metadata.yaml"
        comp = (compression or "none").lower()
        comp_map = {"zstd": "zstd", "lz4": "lz4", "none": "", "": ""}
        if comp not in comp_map:
            raise BagWriteError(self.path, f"unknown compression {compression!r} (zstd, lz4 or none)")
        if int(chunk_size) <= 0:
            raise BagWriteError(self.path, f"chunk_size must be positive, got {chunk_size!r}")
        self.chunk_size = int(chunk_size)
        self.compression = comp_map[comp]
        self.flush_interval_s = flush_interval_s
        self._flush_interval = None if flush_interval_s is None else float(flush_interval_s)

        if self.path.exists():
            if not self.path.is_dir():
                raise BagWriteError(self.path, "exists and is not a directory")
            existing = list(self.path.iterdir())
            if existing and not overwrite:
                raise BagWriteError(self.path, "bag directory exists and is not empty")
            if overwrite:
                for p in (self.mcap_path, self.metadata_path):
                    if p.exists():
                        p.unlink()
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.mcap_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0), 0o644)
        except OSError as exc:
            raise BagWriteError(self.path, f"cannot create bag: {_os_reason(exc)}") from None

        self._lock = threading.Lock()
        self._failed: "BagWriteError | None" = None
        self._out = _ChunkFile(fd)
        try:
            self._writer = Writer(
                self._out,
                chunk_size=self.chunk_size,
                compression=_COMPRESSION[self.compression],
                index_types=IndexType.ALL,
                repeat_channels=True,
                repeat_schemas=True,
                use_chunking=True,
                use_statistics=True,
                use_summary_offsets=True,
                enable_crcs=True,
            )
            self._writer.start(profile="ros2", library=LIBRARY)
            self._out.flush()  # the header is on disk: a file cut back to a record boundary starts valid
        except (ImportError, UnsupportedCompressionError) as exc:
            os.close(fd)
            raise BagWriteError(self.path, f"compression {comp} unavailable: {exc}") from None
        except OSError as exc:
            os.close(fd)
            raise BagWriteError(self.mcap_path, f"cannot write: {_os_reason(exc)}") from None
        self._pos = self._out.pos  # bytes handed to the file; grows when a chunk is written
        self._kept = 0  # messages in the chunks the OS has taken
        self._start_time: "int | None" = None
        self._end_time: "int | None" = None
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._last_flush = time.monotonic()
        self._closed = False
        # a normal interpreter exit (incl. SystemExit from a signal handler) still closes the bag
        self._atexit = _make_atexit(weakref.ref(self))
        atexit.register(self._atexit)

    # ------------------------------------------------------------------ topics
    def add_topic(self, topic: str, type_name, qos: "dict | Any | list | None" = None, *,
                  definition: "str | None" = None, definition_hash: "str | None" = None) -> int:
        """Register ``topic`` with message type ``type_name`` (``pkg/msg/Type``,
        ``pkg/Type`` or a message class). ``qos``: the QoS its publishers offered, as a
        (partial) dict with string policies or an rclpy QoSProfile, or a list of them
        (one per publisher, as rosbag2 stores them; may be empty); defaults to one
        profile keep_last 10, reliable, volatile. ``definition`` / ``definition_hash``:
        the ``ros2msg`` schema text and its RIHS01 hash to store instead of the
        installed ones (a bag copied from another bag). Re-adding a topic with the
        same type is a no-op; with another type it raises BagWriteError. Returns the
        channel id."""
        with self._lock:
            self._check_open()
            try:
                canonical = normalize_type_name(type_name)
            except BagError as exc:
                raise BagTypeNotFoundError(
                    str(type_name), f"topic {topic}: {exc.reason}", path=self.mcap_path
                ) from None
            known = self._topics.get(topic)
            if known is not None:
                if known.type_name != canonical:
                    raise BagWriteError(
                        self.mcap_path,
                        f"topic {topic} already added with type {known.type_name}, not {canonical}",
                    )
                return known.channel_id
            if not isinstance(topic, str) or not topic:
                raise BagWriteError(self.mcap_path, f"invalid topic name {topic!r}")
            try:
                profiles = _profiles(qos)
            except (ValueError, TypeError, KeyError) as exc:
                raise BagWriteError(self.mcap_path, f"topic {topic}: {exc}") from None
            try:
                schema_id = self._schemas.get(canonical)
                if definition is not None:
                    thash, text = definition_hash, definition
                else:
                    thash = type_hash(canonical)
                    text = schema_text(canonical) if schema_id is None else None
            except BagTypeNotFoundError as exc:
                raise BagTypeNotFoundError(
                    canonical, f"topic {topic}: {exc.reason}", path=self.mcap_path
                ) from None
            if schema_id is None:
                schema_id = self._writer.register_schema(canonical, "ros2msg", text.encode("utf-8"))
                self._schemas[canonical] = schema_id
            metadata = {"offered_qos_profiles": _dump_yaml(profiles).rstrip("\n")}
            if thash:
                metadata["topic_type_hash"] = thash
            channel_id = self._writer.register_channel(topic, "cdr", schema_id, metadata)
            self._topics[topic] = _Topic(topic, canonical, channel_id, profiles, thash)
            return channel_id

    def topics(self) -> dict[str, tuple[str, int]]:
        """``{topic: (type_name, messages written)}``."""
        return {t.name: (t.type_name, t.count) for t in self._topics.values()}

    # ---------------------------------------------------------------- writing
    def write(self, topic: str, cdr_bytes: bytes, log_time_ns: int, publish_time_ns: "int | None" = None) -> None:
        """Append one serialized (CDR) message. ``log_time_ns``: receive time;
        ``publish_time_ns`` defaults to ``log_time_ns``."""
        with self._lock:
            t = self._topics.get(topic)
            if t is None or self._closed:
                if self._failed is not None:
                    raise self._failed
                if self._closed:
                    raise BagWriteError(self.mcap_path, "write to a closed bag")
                raise BagWriteError(self.mcap_path, f"topic {topic} was not added (call add_topic first)")
            if type(cdr_bytes) is not bytes and type(cdr_bytes) is not bytearray:
                cdr_bytes = bytes(cdr_bytes)
            lt = log_time_ns
            pt = log_time_ns if publish_time_ns is None else publish_time_ns
            if not (type(lt) is int and type(pt) is int and 0 <= lt <= _U64_MAX and 0 <= pt <= _U64_MAX):
                lt, pt = self._check_times(topic, log_time_ns, publish_time_ns)
            w = self._writer
            w.add_message(t.channel_id, lt, cdr_bytes, pt)
            t.count += 1
            if self._start_time is None:
                self._start_time = self._end_time = lt
            elif lt < self._start_time:
                self._start_time = lt
            elif lt > self._end_time:
                self._end_time = lt
            if self._out.pos != self._pos:
                # the library closed a full chunk: hand it to the OS now
                self._flush_locked(chunk_done=True)
            elif self._flush_interval is not None and time.monotonic() - self._last_flush >= self._flush_interval:
                self._flush_locked()

    def _check_times(self, topic, log_time_ns, publish_time_ns) -> tuple[int, int]:
        try:
            lt = operator.index(log_time_ns)
            pt = lt if publish_time_ns is None else operator.index(publish_time_ns)
            if 0 <= lt <= _U64_MAX and 0 <= pt <= _U64_MAX:
                return lt, pt
        except TypeError:
            pass
        raise BagWriteError(
            self.mcap_path,
            f"topic {topic}: times must be integers in [0, 2**64) ns, got "
            f"log={log_time_ns!r} publish={publish_time_ns!r}",
        )

    def write_message(self, topic: str, msg, log_time_ns: int, publish_time_ns: "int | None" = None) -> None:
        """Serialize ``msg`` with rclpy and write it. Adds the topic (default QoS)
        with the message's type if it was not added."""
        from rclpy.serialization import serialize_message

        if topic not in self._topics:
            self.add_topic(topic, type(msg))
        try:
            data = serialize_message(msg)
        except Exception as exc:  # rclpy raises TypeError/RuntimeError variants
            raise BagWriteError(
                self.mcap_path, f"topic {topic}: cannot serialize {type(msg).__name__}: {exc}"
            ) from None
        self.write(topic, data, log_time_ns, publish_time_ns)

    def flush(self) -> None:
        """Close the open chunk and hand it to the OS (not fsync)."""
        with self._lock:
            if not self._closed:
                self._flush_locked()

    def _flush_locked(self, chunk_done: bool = False) -> None:
        try:
            if chunk_done:
                self._out.flush()
            else:
                self._writer.flush()  # closes the open chunk (if any) and flushes the file
        except OSError as exc:
            self._fail(exc)
        self._pos = self._out.pos
        self._kept = self.message_count
        self._last_flush = time.monotonic()

    def _fail(self, exc: OSError) -> None:
        """The OS refused a write: cut the file back to its last complete record, stop, raise once."""
        try:
            self._out.cut_back()
        except OSError:
            pass
        self._closed = True
        atexit.unregister(self._atexit)
        try:
            os.close(self._out.fd)
        except OSError:
            pass
        self._failed = BagWriteError(
            self.mcap_path,
            f"cannot write: {_os_reason(exc)}; stopped: the file keeps the {self._kept} messages of its "
            f"complete chunks ({self._out.good} bytes; {self.message_count - self._kept} later messages lost), "
            f"without a summary: BagReader reads it, 'fuzzy-irl bag recover' writes a closed copy")
        raise self._failed

    @property
    def failed(self) -> "BagWriteError | None":
        """The error that stopped the writer (disk full, ...), or None."""
        return self._failed

    # ---------------------------------------------------------------- closing
    def _check_open(self) -> None:
        if self._closed:
            raise BagWriteError(self.mcap_path, "bag is closed")

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self._topics.values())

    def bag_metadata(self) -> dict:
        """The ``rosbag2_bagfile_information`` content (fresh dicts, no shared objects)."""
        start = self._start_time or 0
        duration = 0 if self._start_time is None else self._end_time - self._start_time
        count = self.message_count
        rel = self.mcap_path.name
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type_name,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": [
                            {k: (dict(v) if isinstance(v, dict) else v) for k, v in q.items()} for q in t.qos
                        ],
                        "type_description_hash": t.type_hash or "",
                    },
                    "message_count": t.count,
                }
                for t in self._topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [rel],
            "files": [
                {
                    "path": rel,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }
            ],
            "custom_data": {},
            "ros_distro": ROS_DISTRO,
        }

    def close(self) -> None:
        """Finish the .mcap (summary, indexes, rosbag2 metadata record) and write
        metadata.yaml. Idempotent."""
        with self._lock:
            if self._closed:
                return
            self._flush_locked()  # close the open chunk: the metadata record follows all chunks
            try:
                info = self.bag_metadata()
                self._writer.add_metadata("rosbag2", {"serialized_metadata": _dump_yaml(info)})
                self._writer.finish()  # summary and footer, into our buffer
                self._out.flush()
                os.fsync(self._out.fd)
            except OSError as exc:
                self._fail(exc)
            self._closed = True
            atexit.unregister(self._atexit)
            os.close(self._out.fd)
            text = _dump_yaml({"rosbag2_bagfile_information": self.bag_metadata()})
            tmp = self.metadata_path.with_name("metadata.yaml.tmp")
            try:
                tmp.write_text(text, encoding="utf-8")
                os.replace(tmp, self.metadata_path)
            except OSError as exc:
                try:
                    tmp.unlink()
                except OSError:
                    pass
                raise BagWriteError(self.metadata_path, f"cannot write: {_os_reason(exc)} (the closed "
                                    f"{self.mcap_path.name} reads on its own)") from None

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"<BagWriter {self.path} {state} topics={len(self._topics)} messages={self.message_count}>"
