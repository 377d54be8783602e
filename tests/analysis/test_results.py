"""The summary of a batch (what ``edcbba run`` prints) against a direct pandas computation."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from analysis.results import summary_frame, summary_keys


@pytest.fixture
def runs() -> pd.DataFrame:
    rng = np.random.default_rng(3)
    n = 60
    frame = pd.DataFrame(
        {
            "run_id": [f"r{i}" for i in range(n)],
            "protocol": rng.choice(["ed-cbba", "cbba", "acbba"], n),
            "world.agents.count": rng.choice([10, 5, 20], n),
            "channel.loss.p": rng.choice([0.0, 0.3], n),
            "converged": rng.random(n) < 0.7,
            "rounds": rng.integers(3, 40, n),
            "frames": rng.integers(10, 400, n).astype(float),
            "frames_total": rng.integers(10, 900, n),
            "frame_bytes_total": rng.integers(1000, 90000, n),
            "total_score": rng.random(n) * 1000,
        }
    )
    frame["algorithm.protocol"] = frame["protocol"]
    frame.loc[~frame["converged"], "frames"] = np.nan  # no count to agreement
    return frame


def direct(runs: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    return runs.groupby(keys, sort=False, dropna=False).agg(
        runs=("run_id", "size"),
        converged=("converged", "sum"),
        rounds=("rounds", "mean"),
        frames=("frames", "mean"),
        frames_total=("frames_total", "mean"),
        frame_bytes_total=("frame_bytes_total", "mean"),
        total_score=("total_score", "mean"),
    ).reset_index()


@pytest.mark.parametrize(
    "swept",
    [
        [],
        ["algorithm.protocol"],
        ["world.agents.count", "algorithm.protocol"],
        ["algorithm.protocol", "channel.loss.p", "world.agents.count"],
    ],
)
def test_summary_frame_matches_a_direct_groupby(runs, swept):
    keys = summary_keys(swept)
    assert keys[0] == "protocol" and "algorithm.protocol" not in keys
    frame = summary_frame(runs, swept)
    expected = direct(runs, keys)
    assert list(frame.columns) == [*keys, "runs", "converged", "rounds", "frames",
                                   "frames_total", "frame_bytes_total", "total_score"]  # fmt: skip
    pd.testing.assert_frame_equal(frame, expected, check_dtype=False)
    # Keys keep their dtypes: an agent count prints as 5, not 5.0.
    for key in keys:
        assert frame[key].dtype == runs[key].dtype


def test_summary_frame_groups_in_order_of_first_run(runs):
    frame = summary_frame(runs, ["algorithm.protocol"])
    assert list(frame["protocol"]) == list(dict.fromkeys(runs["protocol"]))
    assert frame["runs"].sum() == len(runs)


def test_summary_frame_keeps_a_missing_swept_value_as_a_group(runs):
    runs = runs.astype({"channel.loss.p": object})
    runs.loc[:9, "channel.loss.p"] = None
    frame = summary_frame(runs, ["channel.loss.p"])
    assert frame["runs"].sum() == len(runs)
    assert frame["channel.loss.p"].isna().sum() == runs["protocol"][:10].nunique()
