"""Every command printed in the docs is run, so a command that stops working fails the suite.

The docs: README.md, bags/README.md, CONTRIBUTING.md and every docs/*.md (``DOCS``). The commands are extracted from
them when the tests are collected: nothing is hard-coded here. A command printed in more than one doc runs once
(its first place in ``DOCS`` order names it).

What counts as a command
------------------------
* Every command in a fenced ```bash (or ```sh) block. A logical command is a line plus its ``\\``
  continuation lines; blank lines and comment lines are dropped; a trailing ``# comment`` stays in the text
  (bash ignores it).
* A block whose lines share shell state -- a background job (``&``), ``$!``, a variable assignment or
  ``export``, ``kill``/``wait`` -- is ONE command: the whole block runs as one bash script (bags/README.md's
  recording and replaying snippets: ``recorder &``, ``REC=$!``, ..., ``kill -INT $REC; wait $REC``). Any other
  block gives one test case per command.
* Also inline code spans in the prose that are a whole ``fuzzy-irl experiment …`` or ``fuzzy-irl render …``
  command (docs/results.md and README.md print the command behind each table), or end in ``--help``. Spans with a
  placeholder (``<node>``, ``…``) are not commands.

How each runs (one parametrized case per command, id ``<readme>::<section>::<command>``)
-----------------------------------------------------------------------------------------
* ``bash -c`` on the text as printed, working directory the repository root, stdin closed, in the case's own
  loopback ROS environment (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, a ``ROS_DOMAIN_ID`` reserved for the
  case, a private ``ROS_HOME``) with the venv's ``bin/`` first on ``PATH`` (a user with the venv active: the
  inline spans say ``fuzzy-irl``, the blocks ``.venv/bin/fuzzy-irl``).
* A fixed ``ROS_DOMAIN_ID=<n>`` in the text is replaced by the case's own id (the docs say "any free id").
* Output paths are redirected into a temporary folder by replacing the path text wherever it appears in
  any of the docs, so no test writes into the repository. Output paths: the (relative) value of ``output:=``,
  ``--out``, ``--json``, and a positional argument naming a path under ``bags/``, ``out/`` or ``runs/`` that
  git does not track (``bags/my_demo`` of ``record_demo.sh lockstep bags/my_demo 10``). The command with the
  option (else the first with the argument) writes it, and it must exist afterwards; any other command naming
  it (``Check a bag``: ``BagReader('bags/my_demo')``) depends on that one, which then runs first (once per
  session), and fails naming it if it failed. Paths git tracks (``bags/soccer_expert_demo``) are read in place.
* ``fuzzy-irl experiment …`` runs exactly as printed with small overrides appended (argparse: a later option
  wins; a trailing ``# comment`` is dropped first): ``--seeds 1 --max-iterations 2 --jobs 1 --no-progress`` (soccer: also ``--eval-starts 3``)
  --out <tmp> --json <tmp>``, so every printed option is still parsed and validated; the JSON must be written.
* ``fuzzy-irl run …`` ("on a running graph"), unless test/graph/test_graph_assembly.py runs its block (below), runs
  while the graph of README.md's "Assemble the graph yourself" commands (extracted from that block, default
  parameters) runs in the same domain. The README says it exits 0 if the run matched and 1 otherwise: both
  pass if it printed the run's result line.
* A single command starting ``expert_player`` that waits for subscribers (``wait_for_subscribers`` 1 by
  default) gets them from the test: a node on the player's wait topics under ``/demo``, which must receive
  every message of those topics in the bag.
* Pass = exit code 0, no command of a script failed (an ``ERR`` trap prints ``[readme-test] FAILED`` for each
  failing command), every process the command started has exited by the time it ends. A failing case shows
  the tail of its output. After its timeout a command is ended (its whole process group) and fails.

Skipped, with the reason shown
------------------------------
* ``make test`` (and ``make test-quick``, and ``python -m pytest …`` as CONTRIBUTING.md prints it): the suite
  itself; CI runs it.
* ``make demo`` / ``fuzzy-irl demo`` (= ``fuzzy-irl demo --out out/demo``): run by
  test/graph/test_graph_e2e.py::test_graph_scores_like_the_expert (the default goal task; test_graph_matches_expert runs ``--task paper``).
* ``bash scripts/reproduce.sh``: re-measures every table (minutes to hours).
* ``make bench`` and ``python bench/<script>.py`` (benchmarks, minutes each; docs/performance.md) and ``make venv``
  (the suite runs inside the venv it makes).
* README.md's "Assemble the graph yourself" block: test/graph/test_graph_assembly.py runs exactly those lines.
* Any other README.md block whose section heading (``### <section>``) test/graph/test_graph_assembly.py reads: it runs
  that block's commands against its assembled graph (today "Start, follow and stop runs": ``fuzzy-irl run``).

Every case that runs is marked ``slow`` (each starts ROS nodes, a script or an experiment).
"""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes (DDS on loopback)

ROOT = Path(__file__).resolve().parents[1]
#: the docs whose commands are run; README.md and bags/README.md must print ```bash commands (test_readmes_print_commands)
DOCS = ("README.md", "bags/README.md", "CONTRIBUTING.md",
        *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md")))
BASH_DOCS = ("README.md", "bags/README.md")
ASSEMBLY_SECTION = "Assemble the graph yourself"
EXPERIMENT_OVERRIDES = ("--seeds", "1", "--max-iterations", "2", "--jobs", "1", "--no-progress")
RUN_RESULT = re.compile(r"^run \S+: \w+ after \d+ iterations", re.M)  # fuzzy-irl run's last line
FAIL_MARK = "[readme-test] FAILED"
TAIL = 4000


# ------------------------------------------------------------------ extraction
@dataclass(frozen=True)
class Command:
    doc: str  # README path relative to the repository root
    line: int  # line of the command's first line
    section: str  # nearest heading above it
    text: str  # as printed (a script: the whole block)
    kind: str  # "line" (one command of a block), "script" (a block run as one bash script), "inline"

    @property
    def key(self) -> str:
        return f"{self.doc}:{self.line}"

    @property
    def id(self) -> str:
        if self.kind == "script":
            body = [ln for ln in self.text.splitlines() if ln.strip() and not ln.lstrip().startswith(("#", "export "))]
            head = "script[" + " ".join(_argv(body[0])[:2] if body else []) + " ...]"
        else:
            head = " ".join(_argv(self.text)) or self.text
        head = re.sub(r"(^|[\s\[])\.venv/bin/", r"\1", head)
        return re.sub(r"[^\w.:/,=+-]+", "_", f"{self.doc}::{self.section}::{head}")[:140]


_FENCE = re.compile(r"^\s*```\s*([\w+-]*)")
_HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*#*\s*$")
_SHARED_STATE = re.compile(r"&\s*(#.*)?$|\$!|^\s*export\s|^\s*[A-Za-z_]\w*=|^\s*(kill|wait)\b")
_PLACEHOLDER = re.compile(r"[<>{}…]|\.\.\.")


def _argv(text: str) -> list[str]:
    try:
        return shlex.split(text.replace("\\\n", " "), comments=True)
    except ValueError:
        return text.split()


def _logical_lines(lines: list[tuple[int, str]]) -> list[tuple[int, str]]:
    out, buf, first = [], [], None
    for no, raw in lines:
        if not buf and (not raw.strip() or raw.lstrip().startswith("#")):
            continue
        if first is None:
            first = no
        buf.append(raw.rstrip())
        if raw.rstrip().endswith("\\"):
            continue
        out.append((first, "\n".join(buf)))
        buf, first = [], None
    if buf:
        out.append((first, "\n".join(buf)))
    return out


def _block_commands(doc: str, section: str, lines: list[tuple[int, str]]) -> list[Command]:
    logical = _logical_lines(lines)
    if len(logical) > 1 and any(_SHARED_STATE.search(t) for _, t in logical):
        body = [raw for _, raw in lines]
        while body and not body[-1].strip():
            body.pop()
        while body and not body[0].strip():
            body.pop(0)
        return [Command(doc, logical[0][0], section, "\n".join(body), "script")]
    return [Command(doc, no, section, text, "line") for no, text in logical]


def _is_inline_command(span: str) -> bool:
    words = span.split()
    if len(words) < 2 or _PLACEHOLDER.search(span):
        return False
    if words[-1] == "--help":
        return True
    return re.sub(r"^\.venv/bin/", "", words[0]) == "fuzzy-irl" and words[1] in ("experiment", "render")


def extract(doc: str) -> list[Command]:
    """The commands of one README, in order (see the module docstring)."""
    path = ROOT / doc
    if not path.exists():
        return []
    commands: list[Command] = []
    section, fence, block = "", None, []
    prose: list[tuple[int, str, str]] = []  # (line, section, text) of the prose, for inline spans
    for no, line in enumerate(path.read_text().splitlines(), 1):
        m = _FENCE.match(line)
        if fence is None:
            if m:
                fence, block = m.group(1).lower(), []
                continue
            h = _HEADING.match(line)
            if h:
                section = h.group(1).strip()
                prose.append((no, section, ""))
                continue
            prose.append((no, section, line))
        elif line.strip().startswith("```"):
            if fence in ("bash", "sh", "shell"):
                commands += _block_commands(doc, section, block)
            fence = None
        else:
            block.append((no, line))
    para: list[tuple[int, str, str]] = []  # inline spans, per paragraph (a span may wrap a line)
    for item in prose + [(0, "", "")]:
        if item[2].strip():
            para.append(item)
            continue
        text = "\n".join(t for _, _, t in para)
        for m in re.finditer(r"`([^`]+)`", text):
            span = " ".join(m.group(1).split())
            if _is_inline_command(span):
                k = text.count("\n", 0, m.start())
                commands.append(Command(doc, para[k][0], para[k][1], span, "inline"))
        para = []
    seen, unique = set(), []
    for c in sorted(commands, key=lambda c: c.line):
        norm = " ".join(c.text.split())
        if norm not in seen:
            seen.add(norm)
            unique.append(c)
    return unique


def _unique(commands: list[Command]) -> list[Command]:
    """The commands in DOCS order, each text once (README.md and docs/results.md print some of the same)."""
    seen, out = set(), []
    for c in commands:
        norm = " ".join(c.text.split())
        if norm not in seen:
            seen.add(norm)
            out.append(c)
    return out


COMMANDS: list[Command] = _unique([c for doc in DOCS for c in extract(doc)])
BY_KEY = {c.key: c for c in COMMANDS}


# ------------------------------------------------------------- output paths
def _git_tracked() -> set[str]:
    """Paths git tracks, and every folder holding one (fallback when git is missing: what exists)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
        files = [f for f in out.decode().split("\0") if f]
    except (OSError, subprocess.CalledProcessError):
        files = [str(p.relative_to(ROOT)) for p in ROOT.rglob("*") if ".venv" not in p.parts]
    tracked = set()
    for f in files:
        parts = f.split("/")
        tracked.update("/".join(parts[:i]) for i in range(1, len(parts) + 1))
    return tracked


TRACKED = _git_tracked()
OUTPUT_FOLDERS = ("bags", "out", "runs")  # where commands write: recordings, demo/render output, experiment runs
_OUTPUT_OPT = re.compile(r"""(?:output:=|--out[ =]|--json[ =])["']?([^\s"';&|)]+)""")


def _explicit_outputs(text: str) -> list[str]:
    return [p.rstrip("/") for p in _OUTPUT_OPT.findall(text) if not p.startswith(("/", "$", "~"))]


def _positional_outputs(text: str) -> list[str]:
    """Arguments (not options, not the program) naming an untracked path under OUTPUT_FOLDERS."""
    words = [w.rstrip("/") for line in text.splitlines() for w in _argv(line.rstrip("\\"))[1:]]
    return [w for w in words if not w.startswith("-") and "/" in w and w.split("/")[0] in OUTPUT_FOLDERS
            and w not in TRACKED and re.fullmatch(r"[\w./-]+", w)]


#: output path -> key of the command that writes it (an output option, else the first positional argument)
WRITER: dict[str, str] = {}
for _c in COMMANDS:
    for _p in _explicit_outputs(_c.text):
        WRITER.setdefault(_p, _c.key)
for _c in COMMANDS:
    for _p in _positional_outputs(_c.text):
        WRITER.setdefault(_p, _c.key)


def _path_re(path: str) -> re.Pattern:
    return re.compile(r"(?<![\w./-])" + re.escape(path) + r"(?![\w.-])")


# ----------------------------------------------------------------------- plans
def _prog(argv: list[str]) -> tuple[str, list[str]]:
    return (os.path.basename(argv[0]), argv[1:]) if argv else ("", [])


def _command_proper(argv: list[str]) -> tuple[str, list[str]]:
    """The program and its arguments behind leading ``NAME=value`` assignments and ``nice [-n N]``."""
    i = 0
    while i < len(argv) and re.fullmatch(r"[A-Za-z_]\w*=.*", argv[i]):
        i += 1
    if i < len(argv) and os.path.basename(argv[i]) == "nice":
        i += 1
        if i < len(argv) and argv[i] == "-n":
            i += 2
        elif i < len(argv) and re.fullmatch(r"-n?-?\d+", argv[i]):
            i += 1
    return _prog(argv[i:])


ASSEMBLY_TEST = ROOT / "test" / "graph" / "test_graph_assembly.py"


def _read_by_assembly_test(section: str) -> bool:
    """test/graph/test_graph_assembly.py extracts this README section's block and runs it (it names the heading)."""
    try:
        return f"### {section}" in ASSEMBLY_TEST.read_text()
    except OSError:
        return False


def skip_reason(c: Command) -> str | None:
    if ASSEMBLY_SECTION.lower() in c.section.lower():
        return (f'README.md\'s "{ASSEMBLY_SECTION}" block is run by test/graph/test_graph_assembly.py '
                "(exactly those lines, shuffled)")
    if c.doc == "README.md" and c.kind != "inline" and _read_by_assembly_test(c.section):
        return (f'README.md\'s "{c.section}" block is run by test/graph/test_graph_assembly.py '
                "(test_default_commands_in_any_order_reach_matched, against the assembled graph)")
    if c.kind == "script":
        return None
    prog, args = _prog(_argv(c.text))
    if prog == "make" and args[:1] in (["test"], ["test-quick"]):
        return "`make test` is the test suite itself (CI runs it)"
    proper, proper_args = _command_proper(_argv(c.text))
    if proper.startswith("python") and proper_args[:2] == ["-m", "pytest"]:
        return "`python -m pytest …` runs the test suite itself (CI runs it)"
    if (prog == "make" and args[:1] == ["demo"]) or (
            prog == "fuzzy-irl" and args[:1] == ["demo"] and not {"-h", "--help"} & set(args)):
        return ("`make demo` (= `fuzzy-irl demo --out out/demo`) is run by "
                "test/graph/test_graph_e2e.py::test_graph_scores_like_the_expert")
    if prog == "bash" and args and args[0].endswith("scripts/reproduce.sh"):
        return "`bash scripts/reproduce.sh` re-measures every table (minutes to hours)"
    if prog == "make" and args[:1] == ["bench"]:
        return "`make bench` runs the benchmarks (minutes)"
    if proper.startswith("python") and proper_args and proper_args[0].startswith("bench/"):
        return f"`{proper_args[0]}` is a benchmark (minutes; docs/performance.md has its committed output)"
    if prog == "make" and args[:1] == ["venv"]:
        return "`make venv`: the suite runs inside the venv it makes"
    return None


@dataclass
class Plan:
    script: str
    outputs: list[Path] = field(default_factory=list)  # must exist afterwards
    needs: dict[Path, str] = field(default_factory=dict)  # redirected path -> key of the command writing it
    player_bag: Path | None = None  # a single expert_player command waiting for subscribers: its bag
    graph: bool = False  # runs against the README's assembled graph
    ok_codes: tuple[int, ...] = (0,)
    must_print: re.Pattern | None = None
    timeout: float = 120.0


def make_plan(c: Command, shared: Path, own: Path, domain_id: int) -> Plan:
    text = re.sub(r"\bROS_DOMAIN_ID=\d+", f"ROS_DOMAIN_ID={domain_id}", c.text)
    plan = Plan(script="")
    for path, writer in sorted(WRITER.items(), key=lambda kv: -len(kv[0])):
        rx = _path_re(path)
        if not rx.search(text):
            continue
        target = shared / path
        text = rx.sub(lambda _m: str(target), text)
        if writer == c.key:
            plan.outputs.append(target)
        else:
            plan.needs[target] = writer
    argv = _argv(text)
    prog, args = _prog(argv)
    node = args[0] if prog == "fuzzy-irl" and args else prog
    single = c.kind != "script"
    if single and prog == "fuzzy-irl" and args[:1] == ["experiment"] and "--help" not in args:
        json_out = own / "runs.json"  # the printed words (a trailing comment dropped), then the overrides
        extra = ["--eval-starts", "3"] if args[1:2] == ["soccer"] else []  # held-out evaluation: a few starts
        text = shlex.join([*argv, *EXPERIMENT_OVERRIDES, *extra, "--out", str(own / "out"), "--json", str(json_out)])
        plan.outputs.append(json_out)
        plan.timeout = 300.0
    if single and prog == "fuzzy-irl" and args[:1] == ["run"] and "--help" not in args:
        plan.graph, plan.ok_codes, plan.must_print, plan.timeout = True, (0, 1), RUN_RESULT, 300.0
    if single and node == "expert_player" and "wait_for_subscribers:=0" not in text:
        bag = next((a.split(":=", 1)[1] for a in argv if a.startswith("bag:=")), None)
        if bag:
            plan.player_bag = Path(bag) if os.path.isabs(bag) else ROOT / bag
    if not single or prog == "bash":
        plan.timeout = 300.0
    plan.script = f"trap 'echo \"{FAIL_MARK} (exit $?): $BASH_COMMAND\" >&2' ERR\n{text}\n"
    return plan


# ------------------------------------------------------------------- running
@dataclass
class Result:
    code: int | None
    output: str
    problems: list[str]
    folder: Path  # script.sh (what ran) and output.log

    @property
    def ok(self) -> bool:
        return not self.problems

    def report(self) -> str:
        return "; ".join(self.problems) + f"\n---- output tail ({self.folder / 'output.log'}) ----\n" \
            + self.output[-TAIL:]


class DemoListener:
    """Subscribers for an expert_player's wait topics (under /demo), counting what arrives."""

    def __init__(self, bag: Path, domain_id: int):
        import importlib

        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from fuzzy_irl_ros.bagio import BagReader
        from fuzzy_irl_ros.nodes import interfaces as ifc
        from fuzzy_irl_ros.nodes.expert_player import DEMONSTRATION_TOPICS

        reader = BagReader(bag)
        try:
            topics = reader.topics()
        finally:
            reader.close()
        self.expected: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node("readme_demo_listener", context=self.ctx)
        qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        for bare in DEMONSTRATION_TOPICS:
            name = "/" + bare.lstrip("/")
            if name not in topics:
                continue
            type_name, count = topics[name]
            pkg, _, cls = type_name.split("/")
            msg_type = getattr(importlib.import_module(f"{pkg}.msg"), cls)
            out = f"/{ifc.DEMO_PREFIX}{name}"  # the player's default topic_prefix, root namespace
            self.expected[out], self.counts[out] = count, 0
            self.node.create_subscription(msg_type, out, lambda _m, t=out: self._count(t), qos)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _count(self, topic: str) -> None:
        self.counts[topic] += 1

    def _spin(self) -> None:
        try:
            self.ex.spin()
        except Exception:  # the context was shut down
            pass

    def close(self) -> None:
        self.ctx.try_shutdown()
        self.thread.join(5)
        self.node.destroy_node()


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
        return True
    except (ProcessLookupError, PermissionError):
        return False


def _end_group(pgid: int) -> None:
    """End what is left of a process group this test started (by its id): SIGINT, then SIGKILL."""
    for sig, grace in ((signal.SIGINT, 10.0), (signal.SIGKILL, 5.0)):
        if not _group_alive(pgid):
            return
        try:
            os.killpg(pgid, sig)
        except ProcessLookupError:
            return
        end = time.monotonic() + grace
        while time.monotonic() < end and _group_alive(pgid):
            time.sleep(0.1)


def _graph_argvs() -> list[list[str]]:
    """The node commands of README.md's "Assemble the graph yourself" block, as printed."""
    block = next((c for c in COMMANDS if c.doc == "README.md" and ASSEMBLY_SECTION.lower() in c.section.lower()),
                 None)
    assert block is not None, f'README.md has no "{ASSEMBLY_SECTION}" block to start a graph from'
    argvs = []
    for _, text in _logical_lines(list(enumerate(block.text.splitlines()))):
        argv = _argv(text)
        if argv and argv[0] != "export":
            argvs.append(argv)
    return argvs


def run_command(c: Command, shared: Path, own: Path) -> Result:
    from fuzzy_irl_ros.rosenv import loopback_env, release_domain_id, unique_domain_id

    own.mkdir(parents=True, exist_ok=True)
    domain = unique_domain_id()
    listener, graph = None, []
    try:
        plan = make_plan(c, shared, own, domain)
        for path, writer in plan.needs.items():
            dep = run_once(BY_KEY[writer], shared)
            if not dep.ok:
                return Result(None, dep.output, [f"needs {path.relative_to(shared)}, written by {BY_KEY[writer].id} "
                                                 f"({writer}), which failed: {dep.problems}"], dep.folder)
        env = loopback_env(domain)
        env["ROS_HOME"] = str(own / "ros_home")
        env["PATH"] = os.pathsep.join([str(Path(sys.prefix) / "bin"), env.get("PATH", "")])
        for p in plan.outputs:
            p.parent.mkdir(parents=True, exist_ok=True)
        problems: list[str] = []
        if plan.player_bag is not None:
            listener = DemoListener(plan.player_bag, domain)
        if plan.graph:
            for argv in _graph_argvs():
                with open(own / f"graph_{os.path.basename(argv[0])}.log", "w") as f:
                    graph.append(subprocess.Popen(argv, cwd=ROOT, env=env, stdin=subprocess.DEVNULL, stdout=f,
                                                  stderr=subprocess.STDOUT, start_new_session=True))
        (own / "script.sh").write_text(plan.script)
        log = own / "output.log"
        with open(log, "w") as f:
            proc = subprocess.Popen(["bash", "-c", plan.script], cwd=ROOT, env=env, stdin=subprocess.DEVNULL,
                                    stdout=f, stderr=subprocess.STDOUT, start_new_session=True)
            try:
                code = proc.wait(plan.timeout)
            except subprocess.TimeoutExpired:
                code = None
                problems.append(f"still running after {plan.timeout:.0f} s (ended)")
            if code is not None and _group_alive(proc.pid):
                problems.append("left processes running after it ended (ended by the test)")
            _end_group(proc.pid)
            if code is None:
                proc.wait(10)
        output = log.read_text(errors="replace")
        if code is not None and code not in plan.ok_codes:
            problems.append(f"exit code {code}")
        failed = [ln for ln in output.splitlines() if ln.startswith(FAIL_MARK)]
        if failed and plan.ok_codes == (0,):
            problems.append("failing command(s): " + " | ".join(failed))
        if plan.must_print is not None and not plan.must_print.search(output):
            problems.append(f"printed no line matching {plan.must_print.pattern!r}")
        for p in plan.outputs:
            if not p.exists():
                problems.append(f"did not write {p}")
        if listener is not None:
            time.sleep(0.5)
            if listener.counts != listener.expected:
                problems.append(f"demo subscribers got {listener.counts}, the bag has {listener.expected}")
        if graph:  # the player exits by itself once the bag is played; the other nodes must still run
            dead = [f"{os.path.basename(p.args[0])} (exit {p.returncode})" for p in graph if p.poll() is not None
                    and not (os.path.basename(p.args[0]) == "expert_player" and p.returncode == 0)]
            if dead:
                problems.append(f"graph node(s) {dead} exited during the command (logs in {own})")
        return Result(code, output, problems, own)
    finally:
        for p in graph:
            _end_group(p.pid)
            p.wait(10)
        if listener is not None:
            listener.close()
        release_domain_id(domain)


_RESULTS: dict[str, Result] = {}


def run_once(c: Command, shared: Path) -> Result:
    """The result of a command, run at most once per session (it may write a path others read)."""
    if c.key not in _RESULTS:
        _RESULTS[c.key] = run_command(c, shared, shared / "_cases" / re.sub(r"\W+", "_", c.key))
    return _RESULTS[c.key]


@pytest.fixture(scope="module")
def shared_dir(tmp_path_factory) -> Path:
    """Where the READMEs' output paths are redirected: one folder for the module (writers and readers)."""
    return tmp_path_factory.mktemp("readme_outputs")


# ---------------------------------------------------------------------- tests
def test_readmes_print_commands():
    """Extraction still finds ```bash commands in both READMEs (else this module would test nothing), and every
    doc of DOCS exists."""
    for doc in DOCS:
        assert (ROOT / doc).exists(), f"{doc} missing"
    for doc in BASH_DOCS:
        assert [c for c in extract(doc) if c.kind != "inline"], f"no ```bash commands found in {doc}"
    assert len(DOCS) > len(BASH_DOCS), "docs/*.md and CONTRIBUTING.md are not read"


def _params():
    seen: dict[str, int] = {}
    for c in COMMANDS:
        n = seen[c.id] = seen.get(c.id, 0) + 1
        reason = skip_reason(c)
        yield pytest.param(c, id=c.id if n == 1 else f"{c.id}#{n}",
                           marks=[pytest.mark.skip(reason=reason)] if reason else [pytest.mark.slow])


@pytest.mark.parametrize("command", list(_params()))
def test_readme_command(command: Command, shared_dir: Path):
    print(f"{command.key} ({command.section}), as printed:\n{command.text}")
    result = run_once(command, shared_dir)
    print(f"ran {result.folder / 'script.sh'}: exit {result.code}, output in {result.folder / 'output.log'}")
    assert result.ok, f"{command.key}: `{' '.join(command.text.split())}` fails: {result.report()}"
