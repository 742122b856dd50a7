#!/usr/bin/env python3
"""Throughput of fuzzy_irl_ros.bagio (a script, not a test).

    .venv/bin/python bench/bench_bagio.py [-n 100000] [--compression zstd|lz4|none] [--keep DIR]

Prints messages/s for: serialize + write (write_message), raw write (pre-serialized
CDR bytes), our raw read, our read + rclpy deserialize, rosbags AnyReader read +
deserialize, using small geometry_msgs/PoseStamped messages.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fuzzy_irl_ros.bagio import BagReader, BagWriter  # noqa: E402


def rate(n: int, seconds: float) -> str:
    return f"{n / seconds:>12,.0f} msg/s  ({seconds:6.2f} s)"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-n", type=int, default=100_000, help="messages per run (default 100000)")
    ap.add_argument("--compression", default="zstd", choices=("zstd", "lz4", "none"))
    ap.add_argument("--chunk-size", type=int, default=64 * 1024)
    ap.add_argument("--keep", help="write bags under this directory and keep them")
    args = ap.parse_args()

    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message

    n = args.n
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench_bagio_"))
    root.mkdir(parents=True, exist_ok=True)
    t0 = 1_700_000_000_000_000_000
    msgs = []
    for i in range(n):
        m = PoseStamped()
        m.header.frame_id = "map"
        m.header.stamp.sec = i // 1000
        m.header.stamp.nanosec = (i % 1000) * 1_000_000
        m.pose.position.x = float(i)
        m.pose.position.y = i * 0.5
        m.pose.orientation.w = 1.0
        msgs.append(m)
    print(f"{n} PoseStamped messages, compression={args.compression}, chunk_size={args.chunk_size}")
    kw = dict(compression=args.compression, chunk_size=args.chunk_size)

    # serialize only (reference)
    t = time.perf_counter()
    blobs = [serialize_message(m) for m in msgs]
    print(f"  serialize only           {rate(n, time.perf_counter() - t)}")

    # serialize + write
    p1 = root / "ser_write"
    shutil.rmtree(p1, ignore_errors=True)
    t = time.perf_counter()
    with BagWriter(p1, **kw) as bag:
        bag.add_topic("/robot_pose", "geometry_msgs/msg/PoseStamped")
        for i, m in enumerate(msgs):
            bag.write_message("/robot_pose", m, t0 + i * 1000)
    print(f"  serialize + write        {rate(n, time.perf_counter() - t)}")

    # raw write
    p2 = root / "raw_write"
    shutil.rmtree(p2, ignore_errors=True)
    t = time.perf_counter()
    with BagWriter(p2, **kw) as bag:
        bag.add_topic("/robot_pose", "geometry_msgs/msg/PoseStamped")
        write = bag.write
        for i, b in enumerate(blobs):
            write("/robot_pose", b, t0 + i * 1000)
    dt = time.perf_counter() - t
    size = sum(f.stat().st_size for f in p2.iterdir())
    print(f"  raw write                {rate(n, dt)}  bag {size / 1e6:.1f} MB")

    # our raw read
    t = time.perf_counter()
    count = sum(1 for _ in BagReader(p2).messages())
    assert count == n, count
    print(f"  read raw (ours)          {rate(n, time.perf_counter() - t)}")

    # our read + deserialize
    t = time.perf_counter()
    count = 0
    for m in BagReader(p2).read_messages():
        count += 1
    assert count == n, count
    print(f"  read + deserialize (ours){rate(n, time.perf_counter() - t)}")

    # rosbags read + deserialize
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:
        print("  rosbags not installed")
    else:
        t = time.perf_counter()
        count = 0
        with AnyReader([p2]) as ar:
            for conn, _ts, raw in ar.messages():
                ar.deserialize(raw, conn.msgtype)
                count += 1
        assert count == n, count
        print(f"  rosbags read + deser.    {rate(n, time.perf_counter() - t)}")

    # recovery scan of a truncated copy
    cut = root / "cut.mcap"
    data = (p2 / "raw_write_0.mcap").read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    t = time.perf_counter()
    r = BagReader(cut)
    count = sum(1 for _ in r.messages())
    print(f"  recover half-file (ours) {rate(max(count, 1), time.perf_counter() - t)}  "
          f"{count} recovered, recovered={r.recovered}")

    if not args.keep:
        shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
