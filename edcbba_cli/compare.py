"""``edcbba compare``: a results folder's cells side by side, as markdown, CSV, LaTeX or JSON."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import typer

from edcbba.compare import CompareError
from edcbba.compare import compare as compare_runs
from edcbba.results import load_results
from edcbba_cli.output import fail

#: The output formats, by ``--format`` value.
FORMATS = ("md", "csv", "latex", "json")


def compare(
    results: Path = typer.Argument(..., help="results folder written by 'edcbba run'"),
    by: str | None = typer.Option(
        None, "--by", help="columns that make the cells, comma-separated (e.g. protocol)"
    ),
    baseline: str | None = typer.Option(
        None, "--baseline", help="protocol to pair every run with, on the same world"
    ),
    metrics: str | None = typer.Option(
        None,
        "--metrics",
        help="measures, comma-separated [default: frames,frame_bytes,"
        "convergence_time_s,converged]",
    ),
    fmt: str = typer.Option("md", "--format", help="md, csv, latex or json"),
    out: Path | None = typer.Option(None, "--out", help="write to this file [default: stdout]"),
) -> None:
    """Mean and 95% t interval per cell and metric; with --baseline, the paired % change.

    Default metrics (README glossary): frames (on the air up to agreement, digests and
    fragments included), frame_bytes (their on-air bytes), convergence_time_s (time to
    agreement), all three over the runs that agreed; converged (the agreement rate).
    Any runs.parquet measure can be named. Failed runs are left out.
    """
    if fmt not in FORMATS:
        fail(f"--format = {fmt!r}: allowed {', '.join(FORMATS)}")
    try:
        runs = load_results(results).runs
    except (FileNotFoundError, ValueError) as exc:
        fail(str(exc))
    if by is None:
        by = ""
    try:
        table = compare_runs(runs, by, baseline=baseline, metrics=metrics)
    except CompareError as exc:
        fail(_option_name(str(exc)))
    text = render(table, fmt)
    if out is None:
        typer.echo(text, nl=False)
        return
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        fail(f"--out = {str(out)!r}: cannot write there: {exc.strerror or exc}")


def _option_name(message: str) -> str:
    """The library's message with the option it came from: ``by-key 'x'`` -> ``--by 'x'``."""
    for word, option in (("by-key ", "--by "), ("by: ", "--by: "), ("metric ", "--metrics ")):
        if message.startswith(word):
            return option + message[len(word) :]
    if message.startswith("baseline "):
        return "--" + message
    return message


def _cell(value: object) -> str:
    """A value for a text table: floats to 4 significant digits, missing as empty."""
    if value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def render(table: pd.DataFrame, fmt: str) -> str:
    """The table as text in one of :data:`FORMATS` (ending with a newline)."""
    if fmt == "csv":
        return table.to_csv(index=False)
    if fmt == "json":
        return table.to_json(orient="records", indent=1) + "\n"
    cells = [[_cell(v) for v in row] for row in table.itertuples(index=False)]
    if fmt == "latex":
        return table.to_latex(
            index=False, escape=True, na_rep="", float_format=lambda v: f"{v:.4g}"
        )
    header = "| " + " | ".join(str(c) for c in table.columns) + " |"
    rule = "|" + "|".join("---" for _ in table.columns) + "|"
    return "\n".join([header, rule, *("| " + " | ".join(r) + " |" for r in cells)]) + "\n"
