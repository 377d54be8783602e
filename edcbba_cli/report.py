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
    if not (results / "runs.parquet").exists():
        fail(f"RESULTS = {str(results)!r}: no runs.parquet there (not a results folder)")
    _check_tables(results)
    try:
        from analysis.report import write_report_for
    except ImportError as exc:
        fail(f"report needs the plotting extra ({exc.name} missing): pip install 'edcbba[plot]'")
    try:
        path = write_report_for(results, out)
    except OSError as exc:
        fail(f"RESULTS = {str(results)!r}: {exc.strerror or exc} ({exc.filename or results})")
    except ValueError as exc:
        fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    console.print(f"wrote {path} and {path.parent / 'figures'}/")


def _check_tables(results: Path) -> None:
    """Fail, before anything is written, if a table the report reads cannot be read whole."""
    import pyarrow.parquet as pq

    for name in ("runs", "rounds", "assignments"):
        path = results / f"{name}.parquet"
        try:
            pq.read_table(path)
        except Exception as exc:  # noqa: BLE001 - any reader error: a damaged or missing table
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            fail(
                f"{path}: cannot be read ({reason}); run the same 'edcbba run' command "
                "into this folder again to rebuild the tables from their parts"
            )
