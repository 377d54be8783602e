"""``edcbba report``: figures and REPORT.md for a results folder."""

from __future__ import annotations

from pathlib import Path

import typer

from edcbba_cli.output import console, fail


def report(
    results: Path = typer.Argument(..., help="results folder written by 'edcbba run'"),
    out: Path | None = typer.Option(None, "--out", help="where to write [default: RESULTS]"),
) -> None:
    """Figures and REPORT.md for a results folder.

    A folder of CBBA and ED-CBBA runs on the ideal channel gets the paper's figures;
    any other (more protocols, loss, MAC) gets a protocol comparison with CIs.
    """
    try:
        from analysis.report import write_report_for
    except ImportError as exc:
        fail(f"report needs the plotting extra ({exc.name} missing): pip install 'edcbba[plot]'")

    if not (results / "runs.parquet").exists():
        fail(f"RESULTS = {str(results)!r}: no runs.parquet there (not a results folder)")
    try:
        path = write_report_for(results, out)
    except ValueError as exc:
        fail(str(exc))
    console.print(f"wrote {path} and {path.parent / 'figures'}/")
