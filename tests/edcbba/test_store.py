"""The results store: the runs table's columns."""

from __future__ import annotations

import pandas as pd

from edcbba.store import normalise_runs


def test_runs_columns_keep_their_order_whichever_part_comes_first():
    failed = pd.DataFrame([{"run_id": "a", "replicate": 0, "error": "x", "error_details": ""}])
    ok = pd.DataFrame(
        [{"run_id": "b", "replicate": 1, "rounds": 3, "error": None, "error_details": None}]
    )
    one = normalise_runs(pd.concat([failed, ok], ignore_index=True))
    other = normalise_runs(pd.concat([ok, failed], ignore_index=True))
    assert list(one.columns) == list(other.columns) == [
        "run_id", "replicate", "rounds", "error", "error_details",
    ]
