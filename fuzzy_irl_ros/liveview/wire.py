"""What a Foxglove client sees: decoding the live view's messages, a small WebSocket client, and a probe.

:class:`SchemaDecoder` decodes message payloads with the schemas a server advertises: protobuf (a
FileDescriptorSet, as the SDK's typed channels send, decoded with ``google.protobuf`` into a dict the way
the Foxglove app reads it) and JSON. :func:`decode` does the same for a message object the builders made,
through the SDK's own ``encode()`` and ``get_schema()``: the bytes a client receives.

:class:`FoxgloveClient` speaks the Foxglove WebSocket protocol (subprotocol ``foxglove.sdk.v1``; ``serverInfo``,
``advertise``, ``subscribe``, binary message data with opcode 1; client ``advertise``/``unadvertise`` and
binary client messages) with the ``websockets`` library, on a thread of its own: the tests, the benchmark
and anyone checking a live view from a script use it. It is no viewer: open the Foxglove app for that.

The probe: ``python -m fuzzy_irl_ros.liveview.wire ws://127.0.0.1:8765 [--seconds 3] [--drive V,W]`` waits for
the server (``--wait``), subscribes to every channel, prints per topic the messages and their rate, and with
``--drive`` publishes that command (m/s, rad/s) on the Teleop topic at 10 Hz meanwhile, then a stop, and
prints how far the robot went. Exit 0 if scene messages came, 1 otherwise (one ``error:`` line).
"""

from __future__ import annotations

import argparse
import base64
import json
import sys
import struct
import threading
import time
from collections import defaultdict

__all__ = ["SchemaDecoder", "decode", "FoxgloveClient", "SUBPROTOCOL"]

SUBPROTOCOL = "foxglove.sdk.v1"


class SchemaDecoder:
    """Payload → dict, per schema (name, encoding, data)."""

    def __init__(self):
        self._classes: dict[str, object] = {}

    def _protobuf_class(self, name: str, fds: bytes):
        cls = self._classes.get(name)
        if cls is None:
            from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

            pool = descriptor_pool.DescriptorPool()
            for f in descriptor_pb2.FileDescriptorSet.FromString(fds).file:
                pool.Add(f)
            cls = self._classes[name] = message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
        return cls

    def decode(self, schema_name: str, schema_encoding: str, schema: bytes, payload: bytes) -> dict:
        if schema_encoding == "protobuf":
            from google.protobuf.json_format import MessageToDict

            msg = self._protobuf_class(schema_name, schema).FromString(bytes(payload))
            return MessageToDict(msg, preserving_proto_field_name=True)
        return json.loads(bytes(payload).decode("utf-8"))


_DEFAULT = SchemaDecoder()


def decode(message) -> dict:
    """A foxglove.messages object as a client decodes it (through its wire bytes)."""
    schema = type(message).get_schema()
    return _DEFAULT.decode(schema.name, schema.encoding, bytes(schema.data), message.encode())


class FoxgloveClient:
    """A Foxglove WebSocket client on a background thread (see the module docstring).

    ``messages[topic]`` collects (receive time monotonic s, log time ns, decoded dict) for every subscribed
    topic (with ``decode=False``: the payload's size instead of the dict, for a client that must cost little);
    ``server_info`` and ``channels`` (topic → advertised channel) fill in as the server sends them.
    """

    def __init__(self, url: str, timeout: float = 10.0, decode: bool = True):
        from websockets.sync.client import connect

        self.url = url
        self.decode = decode
        self._conn = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout, max_size=None)
        self.ws = self._conn.__enter__()  # the connection's own context, left in close()
        self.server_info: dict | None = None
        self.channels: dict[str, dict] = {}
        self.messages: dict[str, list] = defaultdict(list)
        self.decoder = SchemaDecoder()
        self._subs: dict[int, str] = {}
        self._next_sub = 1
        self._next_client_channel = 1
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self.error: Exception | None = None
        self._thread = threading.Thread(target=self._recv_loop, name="foxglove_client", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ receiving
    def _recv_loop(self) -> None:
        try:
            for frame in self.ws:
                if isinstance(frame, str):
                    self._on_text(json.loads(frame))
                elif frame and frame[0] == 0x01:
                    sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                    self._on_data(sub_id, log_time, frame[13:])
        except Exception as exc:  # closed or broken
            if not self._closed.is_set():
                self.error = exc
        finally:
            self._closed.set()

    def _on_text(self, msg: dict) -> None:
        op = msg.get("op")
        with self._lock:
            if op == "serverInfo":
                self.server_info = msg
            elif op == "advertise":
                for c in msg.get("channels", []):
                    self.channels[c["topic"]] = c
            elif op == "unadvertise":
                gone = set(msg.get("channelIds", []))
                self.channels = {t: c for t, c in self.channels.items() if c["id"] not in gone}

    def _on_data(self, sub_id: int, log_time: int, payload: bytes) -> None:
        with self._lock:
            topic = self._subs.get(sub_id)
            channel = self.channels.get(topic) if topic else None
        if channel is None:
            return
        if not self.decode:
            self.messages[topic].append((time.monotonic(), log_time, len(payload)))
            return
        enc = channel.get("schemaEncoding") or ""
        schema = channel.get("schema") or ""
        schema_bytes = base64.b64decode(schema) if enc == "protobuf" else schema.encode()
        decoded = self.decoder.decode(channel.get("schemaName", ""), enc, schema_bytes, payload)
        self.messages[topic].append((time.monotonic(), log_time, decoded))

    # ------------------------------------------------------------------ requests
    def wait_for(self, cond, timeout: float = 10.0, poll: float = 0.02) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            if self._closed.is_set():
                return bool(cond())
            time.sleep(poll)
        return bool(cond())

    def subscribe(self, topics, timeout: float = 10.0) -> None:
        """Subscribe to ``topics`` once the server has advertised them (AssertionError naming any it did not)."""
        topics = list(topics)
        if not self.wait_for(lambda: all(t in self.channels for t in topics), timeout):
            missing = [t for t in topics if t not in self.channels]
            raise AssertionError(f"the server did not advertise {missing} (has {sorted(self.channels)})")
        subs = []
        with self._lock:
            for t in topics:
                sid = self._next_sub
                self._next_sub += 1
                self._subs[sid] = t
                subs.append({"id": sid, "channelId": self.channels[t]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def advertise(self, topic: str, schema_name: str = "geometry_msgs/msg/Twist", encoding: str = "json") -> int:
        cid = self._next_client_channel
        self._next_client_channel += 1
        self.ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": cid, "topic": topic, "encoding": encoding, "schemaName": schema_name}]}))
        return cid

    def unadvertise(self, channel_id: int) -> None:
        self.ws.send(json.dumps({"op": "unadvertise", "channelIds": [channel_id]}))

    def publish(self, channel_id: int, payload) -> None:
        """Send one client message: ``payload`` as bytes, or any JSON-able value (NaN written as ``NaN``)."""
        data = payload if isinstance(payload, (bytes, bytearray)) else json.dumps(payload).encode()
        self.ws.send(struct.pack("<BI", 0x01, channel_id) + bytes(data))

    def publish_twist(self, channel_id: int, linear: float, angular: float) -> None:
        self.publish(channel_id, {"linear": {"x": linear, "y": 0.0, "z": 0.0},
                                  "angular": {"x": 0.0, "y": 0.0, "z": angular}})

    def close(self) -> None:
        self._closed.set()
        try:
            self._conn.__exit__(None, None, None)
        finally:
            self._thread.join(timeout=5.0)


def _connect(url: str, wait_s: float) -> FoxgloveClient:
    end = time.monotonic() + wait_s
    while True:
        try:
            return FoxgloveClient(url, timeout=min(5.0, max(0.5, end - time.monotonic())))
        except Exception as exc:
            if time.monotonic() >= end:
                raise ConnectionError(f"no Foxglove WebSocket server at {url} within {wait_s:g} s "
                                      f"({type(exc).__name__}: {' '.join(str(exc).split())})") from None
            time.sleep(0.3)


def probe(url: str, seconds: float, wait_s: float, drive=None, teleop_topic: str = "/cmd_vel") -> int:
    from . import channels as ch

    client = _connect(url, wait_s)
    try:
        if not client.wait_for(lambda: client.server_info is not None and ch.SCENE in client.channels, wait_s):
            raise ConnectionError(f"{url} did not advertise {ch.SCENE}")
        info = client.server_info
        print(f"server {info.get('name')!r}: capabilities {info.get('capabilities')}, encodings "
              f"{info.get('supportedEncodings')}, {len(client.channels)} channels")
        topics = sorted(client.channels)
        client.subscribe(topics)
        cid = client.advertise(teleop_topic) if drive is not None else None
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            if cid is not None:
                client.publish_twist(cid, *drive)
            time.sleep(0.1)
        if cid is not None:
            client.publish_twist(cid, 0.0, 0.0)
            time.sleep(0.3)
        span = time.monotonic() - t0
        for t in topics:
            c, n = client.channels[t], len(client.messages[t])
            print(f"  {t:20s} {c.get('schemaName', ''):24s} {n:5d} messages, {n / span:5.1f}/s")
        if drive is not None:
            poses = [m["robot"] for _, _, m in client.messages[ch.SIMULATOR] if m.get("robot")]
            if len(poses) >= 2:
                a, b = poses[0], poses[-1]
                print(f"drove {drive[0]:g} m/s, {drive[1]:g} rad/s for {seconds:g} s on {teleop_topic}: robot "
                      f"({a['x']:.2f}, {a['y']:.2f}) -> ({b['x']:.2f}, {b['y']:.2f}), "
                      f"{((b['x'] - a['x']) ** 2 + (b['y'] - a['y']) ** 2) ** 0.5:.2f} m")
            else:
                print("drove, but no robot poses came (is a simulator running, in realtime mode?)")
        if not client.messages[ch.SCENE]:
            raise ConnectionError(f"no {ch.SCENE} messages within {seconds:g} s")
        return 0
    finally:
        client.close()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m fuzzy_irl_ros.liveview.wire",
                                description="probe a live view: what it serves, at what rate; optionally drive")
    p.add_argument("url", nargs="?", default="ws://127.0.0.1:8765")
    p.add_argument("--seconds", type=float, default=3.0, help="how long to listen (default 3)")
    p.add_argument("--wait", type=float, default=30.0, help="how long to wait for the server (default 30 s)")
    p.add_argument("--drive", default=None, metavar="V,W", help="publish this command (m/s, rad/s) meanwhile")
    args = p.parse_args(argv)
    try:
        drive = None if args.drive is None else tuple(float(v) for v in args.drive.split(","))
        if drive is not None and len(drive) != 2:
            raise ValueError(f"--drive takes two numbers V,W, got {args.drive!r}")
        return probe(args.url, args.seconds, args.wait, drive)
    except (ValueError, ConnectionError, OSError) as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
