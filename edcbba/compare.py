"""Protocol comparison over a runs table: means with 95% t intervals, paired changes.

A cell is one combination of the ``by`` columns' values among the runs that completed
(``error`` empty). For each cell and metric: ``n`` (values present), ``mean`` and the
95% interval ``mean +- t_{0.975, n-1} sd / sqrt(n)`` (sd with ddof = 1; NaN bounds for
n < 2). With a baseline protocol, each run is paired with the baseline's run on the same
world (same ``replicate`` and the same value of every other ``by`` column and every
swept column but the protocol), and the per-world change ``100 (x - x_base) / x_base``
(pairs with both values and ``x_base != 0``) gets the same mean and interval.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from edcbba.schema import ERROR_COLUMNS, RUN_DTYPES, RUN_MEASURES, RUN_PARAMETERS

#: The metrics compared unless told otherwise (README glossary): frames on the air up
#: to agreement (digests and fragments included), their on-air bytes, the time to
#: agreement (all three over the runs that agreed: NA in the others), and the
#: agreement rate.
DEFAULT_METRICS = ("frames", "frame_bytes", "convergence_time_s", "converged")

#: Columns that name a protocol: never part of what identifies a world.
PROTOCOL_COLUMNS = ("protocol", "algorithm.protocol")

#: Columns that are neither a cell key nor a metric.
_NOT_KEYS = {"run_id", "_part", *(c.name for c in ERROR_COLUMNS)}

STAT_COLUMNS = ("metric", "n", "mean", "ci_low", "ci_high")
BASELINE_COLUMNS = ("vs_baseline_pct", "vs_baseline_ci_low", "vs_baseline_ci_high")


class CompareError(ValueError):
    """A by-key, metric or baseline that the runs table does not have (one line)."""


def swept_columns(runs: pd.DataFrame) -> list[str]:
    """The runs table's swept dotted keys: its columns that the schema does not define."""
    return [c for c in runs.columns if c not in RUN_DTYPES and c not in _NOT_KEYS]


def key_columns(runs: pd.DataFrame) -> list[str]:
    """Columns a cell can be keyed by: the run parameters and the swept keys."""
    params = [c.name for c in RUN_PARAMETERS if c.name in runs.columns and c.name != "run_id"]
    return params + swept_columns(runs)


def metric_columns(runs: pd.DataFrame) -> list[str]:
    """Columns that can be compared: the run measures the table holds."""
    return [c.name for c in RUN_MEASURES if c.name in runs.columns]


def _names(value: str | Sequence[str] | None) -> list[str]:
    """Column names from a list or a comma-separated string, blanks and repeats dropped."""
    if value is None:
        return []
    items = value.split(",") if isinstance(value, str) else list(value)
    names = [str(item).strip() for item in items if str(item).strip()]
    return list(dict.fromkeys(names))


def _check(names: list[str], allowed: list[str], what: str) -> None:
    for name in names:
        if name not in allowed:
            raise CompareError(
                f"{what} {name!r}: not a column of runs; allowed: {', '.join(allowed)}"
            )


def t_quantile(df: int) -> float:
    """The 0.975 quantile of Student's t with ``df`` degrees of freedom."""
    from scipy import stats  # a core dependency, imported here to keep importing cheap

    return float(stats.t.ppf(0.975, df))


def mean_interval(values: np.ndarray) -> tuple[int, float, float, float]:
    """``n``, the mean and its 95% t interval of the values that are not NaN.

    Returns:
        (n, mean, low, high); the mean is NaN for n = 0, the bounds NaN for n < 2.
    """
    present = values[~np.isnan(values)]
    n = int(present.size)
    if n == 0:
        return 0, float("nan"), float("nan"), float("nan")
    mean = float(present.mean())
    if n < 2:
        return n, mean, float("nan"), float("nan")
    half = t_quantile(n - 1) * float(present.std(ddof=1)) / np.sqrt(n)
    return n, mean, mean - half, mean + half


def _floats(column: pd.Series) -> np.ndarray:
    """A column as floats, missing values as NaN (a boolean as 0 / 1: a rate's terms)."""
    return column.astype("Float64").to_numpy(dtype=float, na_value=np.nan)


def _baseline_change(
    cell: pd.DataFrame, base: pd.DataFrame, world: list[str], metric: str
) -> tuple[float, float, float]:
    """Mean and 95% interval of the per-world % change of ``metric`` against the baseline."""
    ours = cell[world].assign(_x=_floats(cell[metric]))
    theirs = base[world].assign(_base=_floats(base[metric]))
    pairs = ours.merge(theirs, on=world, how="inner")
    x, x_base = pairs["_x"].to_numpy(), pairs["_base"].to_numpy()
    usable = ~np.isnan(x) & ~np.isnan(x_base) & (x_base != 0)
    change = 100 * (x[usable] - x_base[usable]) / x_base[usable]
    _, mean, low, high = mean_interval(change)
    return mean, low, high


def compare(
    runs: pd.DataFrame,
    by: str | Sequence[str],
    baseline: str | None = None,
    metrics: str | Sequence[str] | None = None,
) -> pd.DataFrame:
    """Per cell of ``by`` and metric: n, mean and 95% t interval; with a baseline, the change.

    ``converged`` (boolean) is averaged as a rate in [0, 1], with the same t interval.

    Args:
        runs: a runs table (``runs.parquet``); failed runs are left out.
        by: the columns whose distinct values make the cells (a list, or names
            separated by commas).
        baseline: a protocol: adds, per non-baseline cell, the mean and 95% t interval
            over worlds of ``100 (x - x_base) / x_base`` against that protocol's run on
            the same world; ``protocol`` is added to ``by`` if missing.
        metrics: the measures to compare [default: :data:`DEFAULT_METRICS`].

    Returns:
        One row per cell and metric: the by-keys, ``metric``, ``n``, ``mean``, ``ci_low``,
        ``ci_high``, and with a baseline ``vs_baseline_pct``, ``vs_baseline_ci_low``,
        ``vs_baseline_ci_high`` (NaN on the baseline's own rows and where nothing pairs).

    Raises:
        CompareError: an unknown by-key, metric or baseline, naming it and what is allowed.
    """
    keys = _names(by)
    chosen = _names(metrics) or list(DEFAULT_METRICS)
    if not keys:
        allowed = ", ".join(key_columns(runs))
        raise CompareError(f"by: give one or more columns; allowed: {allowed}")
    _check(keys, key_columns(runs), "by-key")
    _check(chosen, metric_columns(runs), "metric")
    done = runs[runs["error"].isna()] if "error" in runs else runs
    base = None
    world: list[str] = []
    if baseline is not None:
        if "protocol" not in keys:
            keys.append("protocol")
        protocols = list(dict.fromkeys(done["protocol"].dropna()))
        if baseline not in protocols:
            raise CompareError(
                f"baseline {baseline!r}: no completed run of it; allowed: {', '.join(protocols)}"
            )
        others = [k for k in (*keys, *swept_columns(runs)) if k not in PROTOCOL_COLUMNS]
        world = list(dict.fromkeys(["replicate", *others]))
        base = done[done["protocol"] == baseline]
        if base.duplicated(world).any():
            raise CompareError(f"baseline {baseline!r}: more than one run on one world")
    return _table(done, keys, chosen, baseline, base, world)


def _table(
    done: pd.DataFrame,
    keys: list[str],
    metrics: list[str],
    baseline: str | None,
    base: pd.DataFrame | None,
    world: list[str],
) -> pd.DataFrame:
    """The long table: one row per cell (in first-seen order) and metric."""
    columns = [*keys, *STAT_COLUMNS, *(BASELINE_COLUMNS if baseline is not None else ())]
    rows = []
    for values, cell in done.groupby(keys, sort=False, dropna=False):
        cell_keys = dict(zip(keys, values, strict=True))
        for metric in metrics:
            n, mean, low, high = mean_interval(_floats(cell[metric]))
            row = {**cell_keys, "metric": metric, "n": n, "mean": mean}
            row.update(ci_low=low, ci_high=high)
            if base is not None:
                nan = (float("nan"),) * 3
                own = cell_keys["protocol"] == baseline
                change = nan if own else _baseline_change(cell, base, world, metric)
                row.update(zip(BASELINE_COLUMNS, change, strict=True))
            rows.append(row)
    table = pd.DataFrame(rows, columns=columns)
    return table.astype({"n": "int64"})
