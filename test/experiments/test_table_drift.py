"""Every committed table still comes out of the code: a few of its seeds are re-run and must give the
per-seed iterations and matched of its ``runs/<table>/runs.json``, so a change that moves a result cannot
land without its re-measured table.

How a table was made is read, not written here: the command comes from ``scripts/reproduce.sh`` (the
``run <table> <fuzzy-irl args>`` line that writes ``runs/<table>/``, loops and variables expanded), and
the JSON's own settings (everything but ``runs``) must equal those the same command writes now. The
command is re-run in-process (``fuzzy_irl_ros.cli.main``) with a later ``--first-seed S --seeds 1
--methods M --readings R`` (argparse: the last wins) for the chosen runs, and ``--jobs 1``.

Which runs: per (reading, method, maze, sweep values: rounds, demos) group of a table, its fastest matched run (a matched run
pins its iteration count); of those the ones that took less than ``MAX_RUN_S`` when measured, at most
``PER_TABLE``, fastest first — or, if none did, the table's fastest matched run (if no run matched, its fastest
run). Soccer's held-out evaluation (``--eval-starts``) happens after the IRL run and
does not change it, so it is switched off here; nor is ``--reuse FILE`` kept, so that a reused run is run again.
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "reproduce.sh"
MAX_RUN_S = 0.5
PER_TABLE = 3
DEFAULTS = {"SEEDS": "100"}  # the script's ${NAME:-default} carry their own defaults
#: per-run fields of a sweep inside one table (a run is one value of each) and the option that runs one value
SWEEPS = {"rounds": "--rounds", "demos": "--demos", "maxent_learning_rate": "--maxent-learning-rate"}


def _expand(text: str, env: dict) -> str:
    text = re.sub(r"\$\{(\w+):-([^}]*)\}", lambda m: env.get(m.group(1), m.group(2)), text)
    return re.sub(r"\$\{?(\w+)\}?", lambda m: env.get(m.group(1), m.group(0)), text)


def table_commands() -> dict[str, list[str]]:
    """``{table: fuzzy-irl argv}`` of every ``run <table> …`` in scripts/reproduce.sh."""
    text = SCRIPT.read_text().replace("\\\n", " ")
    commands = {}
    for m in re.finditer(r"for (\w+) in ([^;]+); do((?:(?!\bfor\b).)*?)done", text, re.S):  # innermost loops
        for value in m.group(2).split():
            for line in re.findall(r"\brun (\S+ [^;\n]*)", m.group(3)):
                argv = shlex.split(_expand(line, {**DEFAULTS, m.group(1): value}))
                commands[argv[0]] = argv[1:]
    for line in re.findall(r"^\s*(?:[\w-]+\) )?(?:lane )?run (\S+ [^;\n]*)", text, re.M):  # a case's runs, one a line
        argv = shlex.split(_expand(line, DEFAULTS))
        if "$" not in argv[0]:  # a loop's body: expanded above
            commands[argv[0]] = argv[1:]
    return commands


COMMANDS = table_commands()
#: folders of runs.json files that are no table of reproduce.sh (runs/refactor-check: a before/after comparison)
NOT_TABLES = ("refactor-check",)
TABLES = sorted(str(p.parent.relative_to(ROOT / "runs")) for p in (ROOT / "runs").glob("**/runs.json")
                if p.relative_to(ROOT / "runs").parts[0] not in NOT_TABLES)


def _settings(doc: dict) -> dict:
    """The JSON's settings, with absolute paths into a checkout cut to the part inside it."""
    def norm(v):
        if isinstance(v, str) and v.startswith("/") and "/config/" in v:
            return v[v.index("/config/") + 1:]
        return v
    return {k: norm(v) for k, v in doc.items() if k != "runs"}


def _without_reuse(argv: list[str]) -> list[str]:
    """``argv`` without ``--reuse FILE`` (which takes runs from another table instead of running them)."""
    out = list(argv)
    while "--reuse" in out:
        i = out.index("--reuse")
        del out[i:i + 2]
    return out


def _chosen(runs: list[dict]) -> list[dict]:
    best = {}
    for r in runs:
        key = (r["reading"], r["method"], r.get("maze"), *(r.get(k) for k in SWEEPS))
        if r["matched"] and (key not in best or r["wall_s"] < best[key]["wall_s"]):
            best[key] = r
    fastest = sorted(best.values(), key=lambda r: r["wall_s"])
    # a table in which no run matched: its fastest run, which must fail again
    return [r for r in fastest if r["wall_s"] < MAX_RUN_S][:PER_TABLE] or fastest[:1] or \
        sorted(runs, key=lambda r: r["wall_s"])[:1]


def test_every_committed_table_has_its_command():
    assert TABLES, "no runs/*/runs.json found"
    missing = [t for t in TABLES if t not in COMMANDS]
    assert not missing, f"tables without a `run <table>` in scripts/reproduce.sh: {missing}"
    assert {"maze", "mountain-car", "soccer-table4"} <= set(TABLES)


@pytest.mark.slow
@pytest.mark.parametrize("table", TABLES)
def test_table_seeds_reproduce(table, tmp_path, monkeypatch, capsys):
    from fuzzy_irl_ros.cli import main

    doc = json.loads((ROOT / "runs" / table / "runs.json").read_text())
    chosen = _chosen(doc["runs"])
    assert chosen, f"runs/{table}: no run to re-run"
    monkeypatch.chdir(ROOT)  # the commands name repository paths relative to the root, as the script runs them
    argv = _without_reuse(COMMANDS[table])
    extra = ["--eval-starts", "0"] if argv[:2] == ["experiment", "soccer"] else []
    for i, r in enumerate(chosen):
        out = tmp_path / f"run{i}.json"
        sweep = [a for k, opt in SWEEPS.items() if r.get(k) is not None for a in (opt, str(r[k]))]
        # a run on a generated maze: that maze alone (generated:<seed>)
        maze = ["--generated", "1", "--maze-seed", r["maze"].split(":")[1]] if r.get("maze") else []
        code = main([*argv, *extra, *sweep, *maze, "--first-seed", str(r["seed"]), "--seeds", "1",
                     "--methods", r["method"], "--readings", r["reading"], "--jobs", "1", "--no-progress",
                     "--json", str(out)])
        assert code == 0, capsys.readouterr().err
        again = json.loads(out.read_text())
        if not sweep and not maze:  # a rerun of one sweep value or one maze writes only that one
            assert _settings(again) == _settings(doc), f"runs/{table}: the command now writes other settings"
        [mine] = [x for x in again["runs"] if x["method"] == r["method"] and x["seed"] == r["seed"]
                  and x.get("maze") == r.get("maze") and all(x.get(k) == r[k] for k in SWEEPS if k in r)]
        assert (mine["iterations"], mine["matched"]) == (r["iterations"], r["matched"]), (
            f"runs/{table}: {r['reading']}/{r['method']} seed {r['seed']}"
            + "".join(f" {k} {r[k]}" for k in SWEEPS if r.get(k) is not None)
            + f" now gives {mine['iterations']} iterations (matched {mine['matched']}), the table says "
              f"{r['iterations']} ({r['matched']}): re-measure the table with scripts/reproduce.sh")
