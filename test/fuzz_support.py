"""Shared pieces of the property-based tests of everything the project reads (Hypothesis).

* :func:`fuzz` — settings every property uses: derandomised (the same cases on every run, so the suite is
  deterministic), no example database, a deadline per case (a hang fails instead of stalling the suite).
* :func:`corruptions` — a strategy of damaged copies of a file's bytes: truncated at any byte, bytes flipped,
  garbage spliced in, a range overwritten, or the text of one line replaced.
* :class:`Seen` — counts the generated cases per property; the tests print the counts, so a run's log says how
  many cases each reader saw.
"""

from __future__ import annotations

from datetime import timedelta

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st


def fuzz(max_examples: int, deadline_s: float = 5.0):
    return settings(max_examples=max_examples, derandomize=True, database=None, deadline=timedelta(seconds=deadline_s),
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture], print_blob=True)


@st.composite
def corruptions(draw, original: bytes) -> bytes:
    """One damaged copy of ``original``."""
    data = bytearray(original)
    kind = draw(st.sampled_from(("truncate", "flip", "splice", "overwrite", "line")))
    if kind == "truncate":
        return bytes(data[: draw(st.integers(0, max(0, len(data) - 1)))])
    if kind == "flip":
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(data) - 1))
            data[i] ^= 1 << draw(st.integers(0, 7))
        return bytes(data)
    if kind == "splice":
        i = draw(st.integers(0, len(data)))
        return bytes(data[:i]) + draw(st.binary(min_size=1, max_size=64)) + bytes(data[i:])
    if kind == "overwrite":
        i = draw(st.integers(0, max(0, len(data) - 1)))
        junk = draw(st.binary(min_size=1, max_size=32))
        data[i:i + len(junk)] = junk
        return bytes(data)
    lines = bytes(data).split(b"\n")
    j = draw(st.integers(0, len(lines) - 1))
    lines[j] = draw(st.text(max_size=40)).encode("utf-8", "surrogatepass")
    return b"\n".join(lines)


#: YAML/JSON values a field should never accept silently, beside plausible ones
odd_values = st.one_of(
    st.none(), st.booleans(), st.text(max_size=12),
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12),
    st.lists(st.floats(allow_nan=True), max_size=3), st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


class Seen:
    """Generated cases per property (printed at the end of each test)."""

    def __init__(self):
        self.counts: dict[str, int] = {}

    def __call__(self, name: str) -> None:
        self.counts[name] = self.counts.get(name, 0) + 1

    def report(self, name: str) -> str:
        return f"{name}: {self.counts.get(name, 0)} generated cases"
