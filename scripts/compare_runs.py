#!/usr/bin/env python3
"""Compare the per-run results of two trees of runs.json files (e.g. before and after a refactor).

    python scripts/compare_runs.py BEFORE_DIR AFTER_DIR [--out REPORT.md]

Every ``runs.json`` under BEFORE_DIR is paired with the file at the same relative path under AFTER_DIR.
A run is identified by (reading, method, seed and, where present, maze, demos, rounds,
maxent_learning_rate); its result is every other field except the wall times (``*_s`` fields), which
depend on the machine. The settings block (everything but ``runs``) is compared too. Prints one line per
file and, for a file that differs, the first differing runs; exit 0 if every file holds the same runs with
the same results, 1 otherwise, 2 on unreadable input. With ``--subset`` the runs of a BEFORE file need only be
among the AFTER file's (e.g. a few seeds re-run against a committed table).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

KEY_FIELDS = ("reading", "method", "seed", "maze", "demos", "rounds", "maxent_learning_rate")


def _is_time(field: str) -> bool:
    return field.endswith("_s")


def _runs_by_key(doc: dict) -> dict:
    out = {}
    for r in doc["runs"]:
        key = tuple((k, r.get(k)) for k in KEY_FIELDS if k in r)
        out[key] = {k: v for k, v in r.items() if k not in KEY_FIELDS and not _is_time(k)}
    return out


def _settings(doc: dict) -> dict:
    def norm(v):  # an absolute path into a checkout: the part inside it
        if isinstance(v, str) and v.startswith("/") and "/config/" in v:
            return v[v.index("/config/") + 1:]
        return v
    return {k: norm(v) for k, v in doc.items() if k != "runs"}


def compare(before: Path, after: Path, subset: bool = False) -> tuple[list[str], bool]:
    lines, same_all = [], True
    files = sorted(p.relative_to(before) for p in before.rglob("runs.json"))
    if not files:
        raise ValueError(f"no runs.json under {before}")
    for rel in files:
        a_path = after / rel
        if not a_path.exists():
            lines.append(f"- `{rel}`: missing after")
            same_all = False
            continue
        b_doc, a_doc = (json.loads(p.read_text()) for p in (before / rel, a_path))
        b_runs, a_runs = _runs_by_key(b_doc), _runs_by_key(a_doc)
        problems = []
        b_set, a_set = _settings(b_doc), _settings(a_doc)
        if b_set != a_set:
            keys = sorted(k for k in set(b_set) | set(a_set) if b_set.get(k) != a_set.get(k))
            problems.append("settings differ: " + ", ".join(f"{k} {b_set.get(k)!r} → {a_set.get(k)!r}" for k in keys))
        if (not set(b_runs) <= set(a_runs)) if subset else set(b_runs) != set(a_runs):
            problems.append(f"run sets differ ({len(b_runs)} before, {len(a_runs)} after)")
        differing = [k for k in b_runs if k in a_runs and b_runs[k] != a_runs[k]]
        for k in differing[:3]:
            fields = sorted(f for f in set(b_runs[k]) | set(a_runs[k]) if b_runs[k].get(f) != a_runs[k].get(f))
            problems.append(f"{dict(k)}: " + ", ".join(f"{f} {b_runs[k].get(f)!r} → {a_runs[k].get(f)!r}"
                                                        for f in fields))
        if differing:
            problems.append(f"{len(differing)} of {len(b_runs)} runs differ")
        same_all &= not problems
        lines.append(f"- `{rel}`: {len(b_runs)} runs, " + ("identical" if not problems else "; ".join(problems)))
    return lines, same_all


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("before", type=Path)
    p.add_argument("after", type=Path)
    p.add_argument("--subset", action="store_true", help="BEFORE's runs need only be among AFTER's")
    p.add_argument("--out", type=Path, default=None, help="also write the report (markdown) here")
    args = p.parse_args(argv)
    try:
        lines, same = compare(args.before, args.after, args.subset)
    except (OSError, ValueError, KeyError, TypeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    text = "\n".join(lines) + f"\n\n{'every file identical' if same else 'DIFFERENCES FOUND'}\n"
    print(text, end="")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
