"""The summary table ``edcbba run`` prints at the end of a batch."""

from __future__ import annotations

import pandas as pd
from rich.table import Table

from analysis.results import summary_frame, summary_keys

#: Header of each measure column of :func:`analysis.results.summary_frame`.
HEADERS = {
    "runs": "runs",
    "converged": "converged",
    "rounds": "rounds",
    "broadcasts": "broadcasts\nto conv.",
    "broadcasts_total": "broadcasts\ntotal",
    "total_score": "total\nscore",
}


def summary_table(runs: pd.DataFrame, swept: list[str]) -> Table:
    """Per protocol and swept value: mean broadcasts, convergence rate, mean total score."""
    keys = summary_keys(swept)
    frame = summary_frame(runs, swept)
    table = Table(title="summary (means over replicates)")
    for key in keys:
        table.add_column(".".join(key.split(".")[-2:]).replace(".", "\n"), no_wrap=True)
    for header in HEADERS.values():
        table.add_column(header, justify="right", no_wrap=True)
    columns = [frame[key] for key in keys] + [frame[column] for column in HEADERS]
    for row in zip(*columns, strict=True):
        values, (n, converged, *means) = row[: len(keys)], row[len(keys) :]
        table.add_row(
            *(str(v) for v in values),
            str(n),
            f"{converged}/{n}",
            *(f"{mean:.1f}" for mean in means),
        )
    return table
