"""``edcbba.compare`` against a direct computation on a small hand-made runs table.

The table has a failed run (left out), a missing value, a cell with one run, a world the
baseline has no run on (unpaired), and a baseline value of 0 (no percentage from it).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from edcbba.compare import DEFAULT_METRICS, CompareError, compare

NAN = float("nan")


def hand_made_runs() -> pd.DataFrame:
    rows = []
    rng = np.random.default_rng(5)
    for p in (0.0, 0.1):
        for protocol in ("cbba", "ed-cbba"):
            for rep in range(4):
                frames = int(rng.integers(50, 200)) if protocol == "cbba" else int(
                    rng.integers(10, 60)
                )
                rows.append(dict(
                    run_id=f"{protocol}-{p}-{rep}", replicate=rep, protocol=protocol,
                    **{"algorithm.protocol": protocol, "channel.loss.p": p},
                    converged=True, convergence_time_s=float(rng.uniform(0.1, 2.0)),
                    frames=frames, frame_bytes=frames * 40, error=None,
                ))  # fmt: skip
    rows.append(dict(
        run_id="stale", replicate=0, protocol="ed-cbba-stale",
        **{"algorithm.protocol": "ed-cbba-stale", "channel.loss.p": 0.0},
        converged=True, convergence_time_s=0.7, frames=33, frame_bytes=1320, error=None,
    ))  # fmt: skip
    runs = pd.DataFrame(rows)
    at = runs.set_index("run_id").index.get_loc
    runs.loc[at("ed-cbba-0.1-1"), ["converged", "convergence_time_s"]] = [False, None]
    runs.loc[at("ed-cbba-0.0-2"), ["frames", "error"]] = [10**6, "RuntimeError: boom"]
    runs.loc[at("cbba-0.0-1"), "frame_bytes"] = 0
    runs = runs.drop(index=at("cbba-0.1-3")).reset_index(drop=True)  # ed-cbba 0.1 rep 3: unpaired
    return runs.astype({
        "replicate": "Int64", "protocol": "string", "algorithm.protocol": "string",
        "converged": "boolean", "convergence_time_s": "Float64", "frames": "Int64",
        "frame_bytes": "Int64", "error": "string",
    })  # fmt: skip


def interval(values: list[float]) -> tuple[int, float, float, float]:
    """Written apart from the module: scipy's t.interval around the sample mean."""
    v = pd.Series(values, dtype=float).dropna()
    if len(v) == 0:
        return 0, NAN, NAN, NAN
    if len(v) == 1:
        return 1, float(v.iloc[0]), NAN, NAN
    if v.std() == 0:  # every value equal (all runs agreed): a zero-width interval
        return len(v), float(v.mean()), float(v.mean()), float(v.mean())
    low, high = stats.t.interval(0.95, len(v) - 1, loc=v.mean(), scale=v.std() / math.sqrt(len(v)))
    return len(v), float(v.mean()), float(low), float(high)


def expected(runs: pd.DataFrame, metric: str, protocol: str, p: float, baseline: str | None):
    ok = runs[runs["error"].isna()]
    cell = ok[(ok["protocol"] == protocol) & (ok["channel.loss.p"] == p)]
    values = [NAN if pd.isna(x) else float(x) for x in cell[metric]]
    out = dict(zip(("n", "mean", "ci_low", "ci_high"), interval(values)))
    if baseline is not None:
        changes = []
        if protocol != baseline:
            for _, run in cell.iterrows():
                match = ok[(ok["protocol"] == baseline) & (ok["channel.loss.p"] == p)
                           & (ok["replicate"] == run["replicate"])]  # fmt: skip
                if len(match) == 0 or pd.isna(run[metric]) or pd.isna(match[metric].iloc[0]):
                    continue
                x, x_base = float(run[metric]), float(match[metric].iloc[0])
                if x_base != 0:
                    changes.append(100 * (x - x_base) / x_base)
        pct = interval(changes) if changes else (0, NAN, NAN, NAN)
        out.update(vs_baseline_pct=pct[1], vs_baseline_ci_low=pct[2], vs_baseline_ci_high=pct[3])
    return out


@pytest.mark.parametrize("baseline", [None, "cbba"])
def test_every_number_matches_a_direct_computation(baseline):
    runs = hand_made_runs()
    table = compare(runs, by=["channel.loss.p", "protocol"], baseline=baseline)
    stat_cols = ["n", "mean", "ci_low", "ci_high"]
    if baseline:
        stat_cols += ["vs_baseline_pct", "vs_baseline_ci_low", "vs_baseline_ci_high"]
    assert list(table.columns) == ["channel.loss.p", "protocol", "metric", *stat_cols]
    cells = [(0.0, "cbba"), (0.0, "ed-cbba"), (0.0, "ed-cbba-stale"), (0.1, "cbba"), (0.1, "ed-cbba")]
    assert len(table) == len(cells) * len(DEFAULT_METRICS)
    for p, protocol in cells:
        for metric in DEFAULT_METRICS:
            row = table[(table["channel.loss.p"] == p) & (table["protocol"] == protocol)
                        & (table["metric"] == metric)]  # fmt: skip
            assert len(row) == 1
            want = expected(runs, metric, protocol, p, baseline)
            for column, value in want.items():
                got = float(row[column].iloc[0])
                assert (math.isnan(got) and math.isnan(value)) or got == pytest.approx(value), (
                    p, protocol, metric, column, got, value,
                )  # fmt: skip


def test_the_cases_the_table_was_made_for():
    table = compare(hand_made_runs(), by="protocol,channel.loss.p", baseline="cbba")
    row = table.set_index(["protocol", "channel.loss.p", "metric"])
    # The failed run is left out: 3 of 4 ed-cbba runs at p = 0.
    assert row.loc[("ed-cbba", 0.0, "frames"), "n"] == 3
    # The missing time: 3 values at p = 0.1 while 4 runs agreed or not.
    assert row.loc[("ed-cbba", 0.1, "convergence_time_s"), "n"] == 3
    assert row.loc[("ed-cbba", 0.1, "converged"), "mean"] == pytest.approx(3 / 4)
    # One run: a mean, no interval; its one pair gives a change but no interval.
    one = row.loc[("ed-cbba-stale", 0.0, "frames")]
    assert one["n"] == 1 and math.isnan(one["ci_low"]) and math.isnan(one["ci_high"])
    assert not math.isnan(one["vs_baseline_pct"]) and math.isnan(one["vs_baseline_ci_low"])
    # The baseline's own rows carry no change.
    assert row.loc[("cbba", 0.0, "frames")][["vs_baseline_pct"]].isna().all()


def test_protocol_is_added_to_the_keys_with_a_baseline():
    table = compare(hand_made_runs(), by="channel.loss.p", baseline="cbba", metrics="frames")
    assert list(table.columns[:3]) == ["channel.loss.p", "protocol", "metric"]


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"by": "nope"}, "by-key 'nope': not a column of runs; allowed: replicate, protocol"),
        ({"by": "protocol", "metrics": "speed"}, "metric 'speed': not a column of runs; allowed: converged"),
        ({"by": "protocol", "baseline": "x"}, "baseline 'x': no completed run of it; allowed: cbba"),
        ({"by": ""}, "by: give one or more columns"),
    ],
)
def test_unknown_names_are_one_line_errors(kwargs, fragment):
    with pytest.raises(CompareError) as caught:
        compare(hand_made_runs(), **kwargs)
    assert fragment in str(caught.value) and "\n" not in str(caught.value)
