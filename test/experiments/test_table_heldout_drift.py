"""The committed soccer tables' held-out shares still come out of the code: a few runs of each table with held-out
evaluation are re-run *with* it, and their shares — the final policy's, the reward transfer's, the expert's and the
random policy's, from the held-out starts — must be those of ``runs/<table>/runs.json``.

The sibling of ``test_table_drift.py`` (which re-runs with ``--eval-starts 0`` and pins iterations and matches):
that one would not see a change to the held-out starts, the play-outs or the transfer learner (where it trains,
for how long). The command is read from ``scripts/reproduce.sh`` the same way (``test_table_drift.table_commands``);
which runs: per table, its fastest run of each learned method (not cloning, which has no transfer; matched or not:
the shares do not depend on it), at most ``PER_TABLE``, fastest first.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_table_drift import COMMANDS, NOT_TABLES, SWEEPS, _without_reuse

ROOT = Path(__file__).resolve().parents[2]
PER_TABLE = 1
#: every share a run with held-out evaluation records
SHARES = ("heldout_touched", "heldout_scored", "transfer_touched", "transfer_scored", "expert_heldout_touched",
          "expert_heldout_scored", "random_heldout_touched", "random_heldout_scored")


def _heldout_tables() -> list[str]:
    """The soccer tables whose runs hold held-out shares."""
    out = []
    for path in sorted((ROOT / "runs").glob("**/runs.json")):
        if path.relative_to(ROOT / "runs").parts[0] in NOT_TABLES:
            continue
        doc = json.loads(path.read_text())
        if doc.get("env") == "soccer" and any(r.get("heldout_scored") is not None for r in doc["runs"]):
            out.append(str(path.parent.relative_to(ROOT / "runs")))
    return out


TABLES = _heldout_tables()


def _chosen(runs: list[dict]) -> list[dict]:
    best = {}
    for r in runs:
        if r.get("transfer_scored") is None:
            continue
        key = r["method"]
        if key not in best or r["wall_s"] < best[key]["wall_s"]:
            best[key] = r
    return sorted(best.values(), key=lambda r: r["wall_s"])[:PER_TABLE]


def test_the_goal_tables_are_guarded():
    assert {"soccer-goal", "soccer-goal-demos", "soccer-kick"} <= set(TABLES)
    assert all(t in COMMANDS for t in TABLES)


@pytest.mark.slow
@pytest.mark.parametrize("table", TABLES)
def test_table_heldout_shares_reproduce(table, tmp_path, monkeypatch, capsys):
    from fuzzy_irl_ros.cli import main

    doc = json.loads((ROOT / "runs" / table / "runs.json").read_text())
    chosen = _chosen(doc["runs"])
    assert chosen, f"runs/{table}: no run with a reward transfer to re-run"
    monkeypatch.chdir(ROOT)
    argv = _without_reuse(COMMANDS[table])
    for i, r in enumerate(chosen):
        out = tmp_path / f"run{i}.json"
        sweep = [a for k, opt in SWEEPS.items() if r.get(k) is not None for a in (opt, str(r[k]))]
        code = main([*argv, *sweep, "--first-seed", str(r["seed"]), "--seeds", "1", "--methods", r["method"],
                     "--readings", r["reading"], "--jobs", "1", "--no-progress", "--json", str(out)])
        assert code == 0, capsys.readouterr().err
        [mine] = [x for x in json.loads(out.read_text())["runs"] if x["method"] == r["method"]
                  and x["seed"] == r["seed"] and all(x.get(k) == r[k] for k in SWEEPS if k in r)]
        assert {k: mine[k] for k in SHARES} == {k: r[k] for k in SHARES}, (
            f"runs/{table}: {r['reading']}/{r['method']} seed {r['seed']}"
            + "".join(f" {k} {r[k]}" for k in SWEEPS if r.get(k) is not None)
            + " now gives other held-out shares: re-measure the table with scripts/reproduce.sh")
