"""Every result table in the docs says what its committed ``runs/**/runs.json`` says, so a table cannot drift from
its file.

Which tables: every Markdown table of docs/results.md and of README.md. Each carries, in an HTML comment right
above it (invisible when rendered), the spec that ties its cells to runs::

    <!-- check: runs/maze/runs.json
    cols: method | reading=paper | reading=ours | file=runs/maze-absorbing/runs.json reading=extended
    rows: | | | file=runs/other/runs.json
    -->

or ``<!-- check: none (why) -->`` for a table that holds no measured result (the paper's numbers, a list of
settings). A table with neither fails. docs/performance.md quotes bench outputs and ``runs/reproduce-times.tsv``,
which are text, not runs: its tables say ``<!-- check: verbatim FILE``, and then every number of a ``num`` column
must occur in FILE (a row's ``file=PATH`` names another) — on the line(s) that contain the row's ``key`` cell (its
first code span) where the spec has a ``key`` column. A figure retyped wrong or left behind by a re-measured output
fails.

The spec
--------
* ``check: FILE`` is the table's default file. ``cols:`` gives one entry per column, separated by ``|``; ``rows:``
  (optional) one per body row. An entry is ``-`` (not checked), a *label* (``method``, ``reading``, ``demos``,
  ``rounds``, ``maxent_learning_rate``: that column's cell, first word, names the run field's value for its row),
  or ``key=value`` filters and options. A cell's runs are those of the file whose fields equal every filter of its
  row's labels, its row entry and its column entry (the row's entry wins over a label, the column's over both).
  Filters: ``key=value`` (a number where the value parses as one) and ``key<value``. Options: ``file=PATH``,
  ``field=NAME`` (default ``iterations``), ``prefix=P`` (the field read is P + field: ``expert_`` for the
  expert's shares), ``agg=sum|count``, ``fail=no`` (an iterations cell that does not
  count failures: another column of the table does), ``vs.key=value`` (the baseline of a ratio or
  Welch p: the cell's runs with ``method=projection`` and these filters). A row entry ``-`` skips the row.
* A file path in a spec must also appear in the visible text of the same section, so a reader can find it.

What a cell is checked for
--------------------------
* ``iterations`` (the default field), over the *matched* runs, as the CLI's tables count them: ``m ± s`` is their
  mean and SD (ddof 1); a bare number their mean (one matched run, or runs that all took as many); ``—`` none
  matched. ``N failed`` counts the runs that did not match (no such words: none did), ``N of M failed`` also the
  runs, ``failed`` alone: every run; ``(stalled)`` after a failure count: every failure stalled, ``(K
  stalled)``: K did (a stalled failure the cell does not mention fails too). ``R×`` is the mean over the
  baseline's mean, ``p=P`` Welch's t-test against the baseline's matched runs (one significant digit, as
  printed). A cell that starts with ``R×`` holds only the ratio (and p): another column counts the runs.
* ``matched``: ``k of n`` — k of the n runs matched.
* ``wins``: ``k of n (sign test p=P)`` — on k of the n mazes where both matched, the mean over the matched runs is
  below the baseline's (as ``experiments.report.group_wins``); ``—`` in the baseline's own row.
* any other field (``a.b``: field b of the dict in field a): ``m ± s`` mean and SD over the runs that have a
  value; a bare number their mean (with ``agg=sum`` their sum, with ``agg=count`` how many have one); ``—`` no
  run has a value.
An empty cell is not checked. Numbers are compared at the precision printed (half a unit of the last digit shown).
"""

from __future__ import annotations

import json
import math
import re
import warnings
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ("README.md", "docs/results.md", "docs/performance.md")
LABELS = ("method", "reading", "demos", "rounds", "maxent_learning_rate")
OPTIONS = ("file", "field", "prefix", "agg", "fail")

_SPEC = re.compile(r"<!--\s*check:(.*?)-->", re.S)
_HEADING = re.compile(r"^#{1,6}\s+(.*)$")
_NUM = r"-?\d+(?:\.\d+)?"


# ------------------------------------------------------------------ parsing the docs
@dataclass
class Table:
    doc: str
    line: int  # of the header row
    section: str
    section_text: str  # the section's visible text (comments removed)
    header: list[str]
    rows: list[list[str]]
    spec: str | None  # the comment's text after "check:", None if there is none

    @property
    def id(self) -> str:
        return f"{self.doc}:{self.line}"


def _cells(line: str) -> list[str]:
    body = line.strip()
    body = body[1:] if body.startswith("|") else body
    body = body[:-1] if body.endswith("|") and not body.endswith("\\|") else body
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", body)]


def tables(doc: str) -> list[Table]:
    """The Markdown tables of a doc (outside code fences), each with its spec comment and section."""
    text = (ROOT / doc).read_text()
    lines = text.splitlines()
    sections: list[tuple[int, str]] = []  # (first line index, heading)
    fence = False
    for i, ln in enumerate(lines):
        if ln.lstrip().startswith("```"):
            fence = not fence
        elif not fence and _HEADING.match(ln):
            sections.append((i, _HEADING.match(ln).group(1).strip()))

    def section_of(i: int) -> tuple[str, str]:
        start, end, name = 0, len(lines), ""
        for j, (k, h) in enumerate(sections):
            if k <= i:
                start, name = k, h
                end = sections[j + 1][0] if j + 1 < len(sections) else len(lines)
        visible = re.sub(r"<!--.*?-->", "", "\n".join(lines[start:end]), flags=re.S)
        return name, visible

    out, i, fence = [], 0, False
    while i < len(lines):
        ln = lines[i]
        if ln.lstrip().startswith("```"):
            fence = not fence
        if (not fence and ln.lstrip().startswith("|") and i + 1 < len(lines)
                and re.fullmatch(r"\s*\|?\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|?\s*", lines[i + 1])):
            header = _cells(ln)
            j = i + 2
            rows = []
            while j < len(lines) and lines[j].lstrip().startswith("|"):
                rows.append(_cells(lines[j]))
                j += 1
            k = i - 1  # the spec: the comment ending right above the table (blank lines allowed)
            while k >= 0 and not lines[k].strip():
                k -= 1
            spec = None
            if k >= 0 and lines[k].rstrip().endswith("-->"):
                start = k
                while start >= 0 and "<!--" not in lines[start]:
                    start -= 1
                m = _SPEC.search("\n".join(lines[start:k + 1]))
                spec = m.group(1) if m else None
            name, visible = section_of(i)
            out.append(Table(doc, i + 1, name, visible, header, rows, spec))
            i = j
            continue
        i += 1
    return out


@dataclass
class Spec:
    file: str
    cols: list[str]
    rows: list[str] = field(default_factory=list)
    verbatim: bool = False


def parse_spec(t: Table) -> Spec | None:
    """None for ``check: none (…)``."""
    assert t.spec is not None, f"{t.id} (section {t.section!r}): table without a <!-- check: … --> comment"
    lines = [ln.strip() for ln in t.spec.strip().splitlines()]
    first = lines[0]
    if first.startswith("none"):
        assert "(" in first, f"{t.id}: `check: none` needs the reason in parentheses"
        return None
    verbatim = first.startswith("verbatim ")
    spec = Spec(file=first.removeprefix("verbatim ").strip(), cols=[], verbatim=verbatim)
    for ln in lines[1:]:
        key, _, value = ln.partition(":")
        if key.strip() == "cols":
            spec.cols = [c.strip() for c in value.split("|")]
        elif key.strip() == "rows":
            spec.rows = [c.strip() for c in value.split("|")]
        elif ln:
            raise AssertionError(f"{t.id}: unknown spec line {ln!r}")
    assert len(spec.cols) == len(t.header), f"{t.id}: {len(spec.cols)} column specs for {len(t.header)} columns"
    assert not spec.rows or len(spec.rows) == len(t.rows), \
        f"{t.id}: {len(spec.rows)} row specs for {len(t.rows)} rows"
    return spec


def _value(text: str):
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            return text


def parse_entry(entry: str) -> dict:
    """``key=value`` / ``key<value`` words → {key: (op, value)}; options as (``opt``, text)."""
    out = {}
    for word in entry.split():
        m = re.fullmatch(r"([\w.]+)(=|<)(.+)", word)
        assert m, f"bad spec word {word!r}"
        key, op, value = m.groups()
        out[key] = ("opt", value) if key in OPTIONS else (op, _value(value))
    return out


def _label(cell: str):
    words = re.sub(r"[*`]", "", cell).split()
    return _value(words[0].rstrip(",;:")) if words else None


# ------------------------------------------------------------------ the runs
@cache
def runs_of(path: str) -> list[dict]:
    doc = json.loads((ROOT / path).read_text())
    return doc["runs"]


def select(runs: list[dict], filters: dict) -> list[dict]:
    def ok(r):
        for key, (op, value) in filters.items():
            if op == "opt" or key.startswith("vs."):
                continue
            have = r.get(key)
            if op == "=" and not (have == value or (isinstance(have, float) and isinstance(value, (int, float))
                                                   and math.isclose(have, value))):
                return False
            if op == "<" and not (have is not None and have < value):
                return False
        return True
    return [r for r in runs if ok(r)]


def _decimals(shown: str) -> int:
    return len(shown.partition(".")[2])


def _close(shown: str, value: float | None) -> bool:
    """``value`` printed at ``shown``'s precision is ``shown`` (half a unit of its last digit)."""
    if value is None:
        return False
    return abs(value - float(shown)) <= 0.5 * 10 ** -_decimals(shown) + 1e-9


def _p_close(shown: str, p: float | None) -> bool:
    """A p-value as printed (``2e-108``, ``0.06``, ``0.26``): within half a unit of its last digit."""
    if p is None:
        return False
    mantissa, _, exponent = shown.partition("e")
    unit = 10.0 ** ((int(exponent) if exponent else 0) - _decimals(mantissa))
    return abs(p - float(shown)) <= 0.5 * unit * (1 + 1e-9)


def welch_p(a: np.ndarray, b: np.ndarray) -> float | None:
    """As experiments.report.summarize computes it."""
    from scipy import stats

    if a.size < 2 or b.size < 2:
        return None
    if np.ptp(a) == 0 and np.ptp(b) == 0:
        return 1.0 if a[0] == b[0] else 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(stats.ttest_ind(a, b, equal_var=False).pvalue)


def _get(run: dict, name: str):
    """A run's field; ``a.b`` reads field b of the dict in field a."""
    value = run
    for part in name.split("."):
        value = value.get(part) if isinstance(value, dict) else None
    return value


def _baseline(filters: dict) -> tuple[str, list[dict]]:
    """The runs a ratio, a Welch p or a sign test compares with: the cell's filters with ``method=projection``,
    then the ``vs.*`` ones."""
    base = {**{k: v for k, v in filters.items() if not k.startswith("vs.")}, "method": ("=", "projection")}
    for k, v in filters.items():
        if k.startswith("vs."):
            base[k[3:]] = ("opt", v[1]) if k[3:] in OPTIONS else v
    path = base["file"][1]
    return path, select(runs_of(path), base)


def _check_wins(text: str, runs: list[dict], filters: dict, bad) -> list[str]:
    """``k of n (sign test p=P)``: on k of the n mazes (``maze``) where both matched, the mean over the matched
    runs is below the baseline's; P the two-sided sign test (ties left out), as report.group_wins."""
    from scipy import stats

    def means(rs):
        by: dict = {}
        for r in rs:
            if r["matched"]:
                by.setdefault(r["maze"], []).append(r["iterations"])
        return {g: float(np.mean(v)) for g, v in by.items()}

    _, base_runs = _baseline(filters)
    if text == "—" and dict(filters).get("method") == ("=", "projection") and not any(
            k.startswith("vs.") for k in filters):
        return []  # the baseline's own row
    mine, base = means(runs), means(base_runs)
    common = [g for g in mine if g in base]
    fewer = sum(mine[g] < base[g] for g in common)
    more = sum(mine[g] > base[g] for g in common)
    m = re.fullmatch(r"(\d+) of (\d+) \(sign test p ?= ?(\S+)\)", text)
    if not m:
        bad("expected `k of n (sign test p=P)`")
    elif (int(m.group(1)), int(m.group(2))) != (fewer, len(common)):
        bad(f"fewer iterations on {fewer} of {len(common)} mazes")
    elif not _p_close(m.group(3), float(stats.binomtest(fewer, fewer + more).pvalue) if fewer + more else None):
        bad("the sign test's p differs")
    return []


def _mean_sd(values: list[float]) -> tuple[float | None, float | None]:
    a = np.asarray(values, dtype=float)
    return (float(a.mean()) if a.size else None), (float(a.std(ddof=1)) if a.size > 1 else None)


def check_cell(cell: str, filters: dict, where: str) -> list[str]:
    """Problems of one cell against its runs (empty: it says what the runs say)."""
    text = re.sub(r"[*`]", "", cell).strip()
    opts = {k: v for k, (op, v) in filters.items() if op == "opt"}
    path = opts["file"]
    runs = select(runs_of(path), filters)
    name = opts.get("field", "iterations")
    fld = opts.get("prefix", "") + name
    problems: list[str] = []

    def bad(what):
        problems.append(f"{where}: {cell!r} — {what} ({len(runs)} runs of {path} with "
                        f"{ {k: v for k, (op, v) in filters.items() if op != 'opt' and not k.startswith('vs.')} })")

    if not runs:
        bad("no run matches the filters")
        return problems
    if fld == "matched":
        m = re.fullmatch(r"(\d+) of (\d+)", text)
        if not m:
            bad("expected `k of n`")
        elif (int(m.group(1)), int(m.group(2))) != (sum(bool(r["matched"]) for r in runs), len(runs)):
            bad(f"the runs: {sum(bool(r['matched']) for r in runs)} of {len(runs)} matched")
        return problems
    if fld == "wins":
        return problems + _check_wins(text, runs, filters, bad)
    if fld != "iterations":
        values = [_get(r, fld) for r in runs]
        values = [v for v in values if v is not None]
        if text in ("—", "-"):
            if values:
                bad(f"{len(values)} runs have a {fld}")
            return problems
        mean, sd = _mean_sd(values)
        m = re.fullmatch(rf"({_NUM})(?: ± ({_NUM}))?", text)
        if not m:
            bad("expected `m ± s` or a number")
        elif opts.get("agg") == "sum":
            if not _close(m.group(1), float(np.sum(values))):
                bad(f"the sum of {fld} is {np.sum(values)}")
        elif opts.get("agg") == "count":
            if not _close(m.group(1), float(len(values))):
                bad(f"{len(values)} runs have a {fld}")
        else:
            if not _close(m.group(1), mean):
                bad(f"the mean of {fld} is {mean}")
            if m.group(2) is not None and not _close(m.group(2), sd if sd is not None else 0.0):
                bad(f"the SD of {fld} is {sd}")
        return problems

    matched = [r for r in runs if r["matched"]]
    its = np.asarray([r["iterations"] for r in matched], dtype=float)
    failures = len(runs) - len(matched)
    stalled = sum(r.get("stalled_at") is not None for r in runs)
    mean, sd = _mean_sd(list(its))
    m = re.match(rf"({_NUM})(?: ± ({_NUM}))?(?![\d.×]| of)", text)  # the matched runs' mean (± SD) comes first
    ratio_only = re.match(rf"{_NUM}×", text) is not None  # a ratio (and p) alone: another column has the rest
    if text != "—" and opts.get("fail") != "no" and not ratio_only:  # "—" says only that none matched; fail=no: another column counts
        m_all = re.match(r"failed\b", text)
        m_fail = re.search(r"(\d+)(?: of (\d+))? failed", text)
        claimed = len(runs) if m_all else int(m_fail.group(1)) if m_fail else 0
        if claimed != failures:
            bad(f"{failures} of {len(runs)} runs failed")
        if m_fail and m_fail.group(2) is not None and int(m_fail.group(2)) != len(runs):
            bad(f"there are {len(runs)} runs")
        m_st = re.search(r"\((\d+ )?stalled\)", text)
        if m_st and stalled != (int(m_st.group(1)) if m_st.group(1) else failures):
            bad(f"{stalled} stalled")
        if not m_st and stalled:
            bad(f"{stalled} of the failures stalled, and the cell does not say so")
    if m is None and not ratio_only:
        if matched:
            bad(f"{len(matched)} runs matched: their mean is missing")
        return problems
    if m is None:
        pass
    elif not _close(m.group(1), mean):
        bad(f"the matched runs' mean is {mean}")
    if m is not None and m.group(2) is not None and not _close(m.group(2), sd if sd is not None else 0.0):
        bad(f"their SD is {sd}")
    if m is not None and m.group(2) is None and sd is not None and sd > 0.5 * 10 ** -_decimals(m.group(1)):
        bad(f"{len(matched)} matched runs with SD {sd}: the cell shows one number")
    m_ratio = re.search(rf"({_NUM})×", text)
    m_p = re.search(r"p ?= ?(\d(?:\.\d+)?(?:e-?\d+)?)", text)
    if m_ratio or m_p:
        base_path, base_runs = _baseline(filters)
        base = np.asarray([r["iterations"] for r in base_runs if r["matched"]], dtype=float)
        if m_ratio:
            ratio = mean / float(base.mean()) if base.size and mean is not None else None
            if not _close(m_ratio.group(1), ratio):
                bad(f"the ratio to the baseline ({base_path}, {base.size} matched) is {ratio}")
        if m_p:
            p = welch_p(its, base)
            if not _p_close(m_p.group(1), p):
                bad(f"Welch p against the baseline ({base_path}) is {p}")
    return problems


_NUMBER = re.compile(r"(?<![\w.])\d[\d,]*(?:\.\d+)?(?:e-?\d+)?")


def _numbers(text: str) -> set[str]:
    return {n.replace(",", "") for n in _NUMBER.findall(text)}


def check_verbatim(t: Table, spec: Spec) -> list[str]:
    """Every number of a ``num`` column occurs in the row's file (``file=`` in its row entry, else the table's)."""
    problems, checked = [], 0
    for n, row in enumerate(t.rows):
        entry = parse_entry(spec.rows[n]) if spec.rows and spec.rows[n] not in ("", "-") else {}
        if spec.rows and spec.rows[n] == "-":
            continue
        path = entry.get("file", ("opt", spec.file))[1]
        if not (ROOT / path).exists():
            problems.append(f"{t.id} row {n + 1}: {path} does not exist")
            continue
        text = (ROOT / path).read_text()
        keys = [re.findall(r"`([^`]+)`", row[i])[:1] or [row[i]] for i, c in enumerate(spec.cols) if c == "key"]
        if keys:  # the numbers must stand on the file's line(s) that name the row's key
            lines = [ln for ln in text.splitlines()
                     if all(re.search(rf"(?<![\w/-]){re.escape(k[0])}(?![\w/-])", ln) for k in keys)]
            if not lines:
                problems.append(f"{t.id} row {n + 1}: no line of {path} names {[k[0] for k in keys]}")
                continue
            text = "\n".join(lines)
        have = _numbers(text)
        for i, c in enumerate(spec.cols):
            if c != "num":
                continue
            for number in sorted(_numbers(re.sub(r"\*", "", row[i]))):
                checked += 1
                if number not in have:
                    problems.append(f"{t.id} row {n + 1} ({row[0]!r}), column {t.header[i]!r}: {number} is not in {path}")
    if not checked:
        problems.append(f"{t.id}: the spec checks no number")
    return problems


def check_table(t: Table) -> list[str]:
    spec = parse_spec(t)
    if spec is None:
        return []
    problems = []
    for path in {spec.file, *re.findall(r"file=(\S+)", " ".join(spec.cols + spec.rows))}:
        if not (ROOT / path).exists():
            problems.append(f"{t.id}: {path} does not exist")
        elif path not in t.section_text and path.removesuffix("/runs.json") not in t.section_text:
            problems.append(f"{t.id}: {path} is not named in the visible text of section {t.section!r}")
    if problems:
        return problems
    if spec.verbatim:
        return check_verbatim(t, spec)
    cols = [parse_entry(c) if c not in ("-", "", "num", "key") and c not in LABELS else c for c in spec.cols]
    checked = 0
    for n, row in enumerate(t.rows):
        assert len(row) == len(t.header), f"{t.id}: row {n + 1} has {len(row)} cells for {len(t.header)} columns"
        row_entry = spec.rows[n] if spec.rows else ""
        if row_entry == "-":
            continue
        labels = {c: ("=", _label(row[i])) for i, c in enumerate(cols) if isinstance(c, str) and c in LABELS}
        row_filters = parse_entry(row_entry) if row_entry else {}
        for i, c in enumerate(cols):
            if not isinstance(c, dict) or not row[i].strip():
                continue
            filters = {"file": ("opt", spec.file), **labels, **row_filters, **c}
            problems += check_cell(row[i], filters, f"{t.id} row {n + 1} ({row[0]!r}), column {t.header[i]!r}")
            checked += 1
    if not checked:
        problems.append(f"{t.id}: the spec checks no cell")
    return problems


ALL_TABLES = [t for doc in DOCS for t in tables(doc)]


def test_the_docs_have_result_tables():
    for doc in DOCS:
        assert [t for t in ALL_TABLES if t.doc == doc and t.spec and not t.spec.strip().startswith("none")], \
            f"{doc}: no checked table found (else this module would test nothing)"


@pytest.mark.parametrize("table", ALL_TABLES, ids=[f"{t.doc}:{t.line}:{t.section[:40]}" for t in ALL_TABLES])
def test_table_says_what_its_runs_say(table: Table):
    problems = check_table(table)
    assert not problems, "\n".join(problems)


# ------------------------------------------------------------------ the checker itself
def _one_table(tmp_doc: str, spec: str, header: str, row: str) -> Table:
    return Table("x.md", 1, "s", tmp_doc, _cells(header), [_cells(row)], spec)


@pytest.mark.parametrize("cell, ok", [
    ("109.9 ± 8.1, 1 failed (stalled)", True),
    ("109.9 ± 8.1, 1 failed", False),  # the failure stalled: the cell must say so
    ("109.9 ± 8.2, 1 failed (stalled)", False),
    ("110.0 ± 8.1, 1 failed (stalled)", False),
    ("109.9 ± 8.1", False),  # a failure left out
    ("100 of 100 failed", False),
])
def test_the_checker_catches_a_drifted_cell(cell, ok):
    t = _one_table("runs/maze/runs.json", " runs/maze/runs.json\ncols: method | reading=ours\n",
                   "| method | ours |", f"| projection | {cell} |")
    assert (not check_table(t)) is ok, check_table(t)


def test_the_checker_catches_a_drifted_ratio_and_p():
    good = "171.6 ± 9.9 (1.56×, p=2e-108)"
    spec = " runs/maze/runs.json\ncols: method | reading=ours\n"
    assert not check_table(_one_table("runs/maze/runs.json", spec, "| method | ours |", f"| ensemble | {good} |"))
    for bad in ("171.6 ± 9.9 (1.57×, p=2e-108)", "171.6 ± 9.9 (1.56×, p=4e-108)"):
        assert check_table(_one_table("runs/maze/runs.json", spec, "| method | ours |", f"| ensemble | {bad} |"))


def test_a_table_without_a_spec_fails():
    t = Table("x.md", 1, "s", "", ["a"], [["1"]], None)
    with pytest.raises(AssertionError, match="without a <!-- check"):
        check_table(t)


def test_the_verbatim_checker_catches_a_retyped_number():
    # 218 is mountain-car's line, 50 maze-fuzzy-features': the key `maze` names only maze's
    for cols, good, bad in (("- | num", "119", "1,190"), ("key | num", "119", "218"), ("key | num", "119", "50")):
        spec = f" verbatim runs/reproduce-times.tsv\ncols: {cols}\n"
        table = Table("x.md", 1, "s", "runs/reproduce-times.tsv", ["entry", "s"], [["`maze`", good]], spec)
        assert not check_table(table), check_table(table)
        table = Table("x.md", 1, "s", "runs/reproduce-times.tsv", ["entry", "s"], [["`maze`", bad]], spec)
        assert check_table(table)
