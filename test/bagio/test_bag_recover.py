"""``fuzzy-irl bag recover IN OUT`` and the writer's behaviour when the OS refuses a write: what survives is
written into a closed bag that rosbags (AnyReader) and the mcap library read message for message."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from fuzzy_irl_ros.bagio import BagReader, BagWriteError, BagWriter, recover

REPO = Path(__file__).resolve().parents[2]
FUZZY_IRL = os.path.join(os.path.dirname(sys.executable), "fuzzy-irl")


def _strings_bag(path: Path, n: int = 300, **kw) -> Path:
    from std_msgs.msg import String, UInt32

    with BagWriter(path, chunk_size=kw.pop("chunk_size", 1024), **kw) as bag:
        bag.add_topic("/latched", "std_msgs/msg/UInt32", {"durability": "transient_local", "depth": 1})
        for i in range(n):
            bag.write_message("/s", String(data=f"{i}"), 1000 + 10 * i)
            if i % 50 == 0:
                bag.write_message("/latched", UInt32(data=i), 1000 + 10 * i + 1)
    return path


def _others(out: Path) -> tuple[list, list]:
    """The /s messages of ``out`` as rosbags and as the mcap library (with mcap_ros2) read them."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as reader:
        by_rosbags = [reader.deserialize(raw, c.msgtype).data for c, _t, raw in reader.messages()
                      if c.topic == "/s"]
    with open(next(out.glob("*.mcap")), "rb") as f:
        by_mcap = [m.data for _s, _c, _m, m in
                   make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=["/s"])]
    return by_rosbags, by_mcap


def _run(*args) -> subprocess.CompletedProcess:
    return subprocess.run([FUZZY_IRL, *args], capture_output=True, text=True, timeout=120, cwd=REPO)


def test_recover_a_cut_bag_with_the_command(tmp_path):
    from mcap.reader import make_reader

    bag = _strings_bag(tmp_path / "bag")
    mcap = next(bag.glob("*.mcap"))
    with open(mcap, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(mcap.read_bytes()[: chunks[len(chunks) // 2].chunk_start_offset + 30])  # inside a chunk
    salvaged = [m.msg.data for m in BagReader(cut).read_messages("/s")]
    assert 100 < len(salvaged) < 300 and salvaged == [str(i) for i in range(len(salvaged))]
    proc = _run("bag", "recover", str(cut), str(tmp_path / "out"))
    assert proc.returncode == 0 and proc.stderr == "", proc.stdout + proc.stderr
    assert proc.stdout.startswith(f"bag recover: {BagReader(cut).message_count} messages on 2 topics from {cut}")
    assert "the input was not closed" in proc.stdout
    out = BagReader(tmp_path / "out")
    assert not out.recovered and (tmp_path / "out" / "metadata.yaml").is_file()
    assert _others(tmp_path / "out") == (salvaged, salvaged)
    # the offered QoS and the definitions travel with the topics
    assert "transient_local" in out.topic_metadata("/latched")["offered_qos_profiles"]
    assert out.topic_metadata("/s")["topic_type_hash"] == BagReader(bag).topic_metadata("/s")["topic_type_hash"]


def test_recover_skips_a_corrupt_chunk_and_keeps_both_sides(tmp_path):
    from mcap.reader import make_reader

    bag = _strings_bag(tmp_path / "bag")
    mcap = next(bag.glob("*.mcap"))
    with open(mcap, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) > 5
    victim = chunks[len(chunks) // 2]
    data = bytearray(mcap.read_bytes())
    data[victim.chunk_start_offset + victim.chunk_length - 5] ^= 0xFF  # inside its compressed records
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(Exception):  # read normally, the damaged chunk is an error
        list(BagReader(bad).messages())
    report = recover(bad, tmp_path / "out")
    assert report.corrupt_chunks == 1 and report.was_closed
    got = _others(tmp_path / "out")[0]
    assert got[0] == "0" and got[-1] == "299" and 200 < len(got) < 300  # one chunk's worth missing
    assert [int(x) for x in got] == sorted(int(x) for x in got)


def test_recover_errors_are_one_line(tmp_path):
    (tmp_path / "junk.mcap").write_bytes(b"not a bag at all\n" * 10)
    _strings_bag(tmp_path / "exists")
    cases = {
        (str(tmp_path / "missing"), str(tmp_path / "o1")): "no such bag directory or .mcap file",
        (str(tmp_path / "junk.mcap"), str(tmp_path / "o2")): "not an MCAP file",
        (str(tmp_path / "exists"), str(tmp_path / "exists")): "bag directory exists and is not empty",
    }
    for (src, dst), why in cases.items():
        proc = _run("bag", "recover", src, dst)
        assert proc.returncode == 2 and proc.stdout == "", proc.stdout + proc.stderr
        lines = proc.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and why in lines[0], proc.stderr
    proc = _run("bag", "recover", str(tmp_path / "junk.mcap"))  # argparse: usage, exit 2
    assert proc.returncode == 2 and "usage:" in proc.stderr


def test_writer_stops_once_when_the_file_size_limit_is_hit(tmp_path):
    """RLIMIT_FSIZE (``ulimit -f``) in a writer process: one BagWriteError naming the file and EFBIG, every later
    write raises it again, close() is quiet, and the file is cut back to its complete chunks."""
    limit = 64 * 1024
    script = textwrap.dedent(f"""
        from fuzzy_irl_ros.bagio import BagWriteError, BagWriter
        from std_msgs.msg import String
        w = BagWriter({str(tmp_path / 'limited')!r}, chunk_size=4096, compression="none")
        errors = []
        for i in range(20000):
            try:
                w.write_message("/s", String(data="%06d " % i + "x" * 100), 1000 + i)
            except BagWriteError as exc:
                errors.append(str(exc))
        w.close()
        print(len(errors), len(set(errors)))
        print(errors[0])
    """)

    def limit_file_size():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                          preexec_fn=limit_file_size, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    counts, first = proc.stdout.splitlines()
    n_errors, n_distinct = map(int, counts.split())
    assert n_errors > 1 and n_distinct == 1
    assert "limited_0.mcap: cannot write: File too large (EFBIG)" in first
    mcap = tmp_path / "limited" / "limited_0.mcap"
    assert mcap.stat().st_size <= limit and not (tmp_path / "limited" / "metadata.yaml").exists()
    kept = [m.msg.data[:6] for m in BagReader(mcap).read_messages()]
    assert f"keeps the {len(kept)} messages" in first
    assert kept == [f"{i:06d}" for i in range(len(kept))] and len(kept) > 100
    recover(tmp_path / "limited", tmp_path / "recovered")
    assert len(_others(tmp_path / "recovered")[0]) == len(kept)


def test_writer_error_is_a_bag_write_error_in_process(tmp_path, monkeypatch):
    """A refused write (here: the OS says EIO on the next write) ends as one BagWriteError; the writer is done."""
    import errno

    from std_msgs.msg import String

    w = BagWriter(tmp_path / "eio", chunk_size=512, compression="none")
    w.write_message("/s", String(data="first"), 1)
    w.flush()
    real_write = os.write

    def failing(fd, data):
        if fd == w._out.fd:
            raise OSError(errno.EIO, "Input/output error")
        return real_write(fd, data)

    monkeypatch.setattr(os, "write", failing)
    with pytest.raises(BagWriteError, match=r"cannot write: Input/output error \(EIO\).*keeps the 1 messages"):
        for i in range(100):
            w.write_message("/s", String(data="x" * 50), 2 + i)
    assert w.failed is not None and w.closed
    w.close()
    monkeypatch.undo()
    assert [m.msg.data for m in BagReader(tmp_path / "eio").read_messages()] == ["first"]
