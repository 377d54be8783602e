"""The ``edcbba`` Typer app: one command per module of this package."""

from __future__ import annotations

import typer

import edcbba
from edcbba_cli.animate import animate
from edcbba_cli.batch import run
from edcbba_cli.compare import compare
from edcbba_cli.report import report
from edcbba_cli.scenarios import protocols, validate
from edcbba_cli.show import show
from edcbba_cli.trace import trace

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Simulate CBBA and ED-CBBA task allocation over a radio network.",
)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"edcbba {edcbba.__version__}")
        raise typer.Exit()


@app.callback()
def _options(
    version: bool = typer.Option(
        False,
        "--version",
        callback=_print_version,
        is_eager=True,
        help="print the version and exit",
    ),
) -> None:
    """Simulate CBBA and ED-CBBA task allocation over a radio network."""


# In the order ``edcbba --help`` lists them.
for command in (validate, run, protocols, report, compare, show, animate, trace):
    app.command()(command)


def main() -> None:
    """Entry point for ``python -m edcbba`` and ``python -m edcbba_cli``."""
    app()
