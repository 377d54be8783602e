"""Golden results: the first runs of shipped scenarios, row for row, value for value.

A failure here means the numbers a study would print have changed. If that is
intended, regenerate with ``python -m tests.golden.regenerate`` and review the diff.

Every count, index, flag and name must be equal. A float may differ in its last bits
from one machine to another, and nowhere else: numpy's ``exp`` takes another path on
a CPU with AVX-512 than on one with AVX2 only, and the two can round differently. So
floats are compared to 1e-12, relative: a change to the algorithm moves far more.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from tests.golden.cases import CASES, PHY_OVERRIDES, golden_rows

HERE = Path(__file__).parent


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("name", sorted(CASES))
def test_rows_match_the_golden_file(name):
    expected = json.loads((HERE / f"{name}.json").read_text())
    actual = json.loads(json.dumps(golden_rows(name)))  # the same JSON round trip
    for table in ("runs", "assignments"):
        want, got = expected[table], actual[table]
        assert len(got) == len(want), f"{table}: {len(got)} rows, golden has {len(want)}"
        for n, (w, g) in enumerate(zip(want, got, strict=True)):
            assert list(g) == list(w), f"{table} row {n}: columns differ"
            # An overridden scenario hashes to another run id; every value must agree.
            skip = ("run_id",) if name in PHY_OVERRIDES else ()
            diff = {k: (w[k], g[k]) for k in w if k not in skip and not _same(w[k], g[k])}
            assert not diff, f"{table} row {n} (run {w.get('run_id')}): golden, now = {diff}"
