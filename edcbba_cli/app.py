"""The ``edcbba`` Typer app: one command per module of this package."""

from __future__ import annotations

import typer

from edcbba_cli.batch import run
from edcbba_cli.report import report
from edcbba_cli.scenarios import protocols, validate
from edcbba_cli.show import show
from edcbba_cli.trace import trace

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Simulate CBBA and ED-CBBA task allocation over a radio network.",
)
# In the order ``edcbba --help`` lists them.
for command in (validate, run, protocols, report, show, trace):
    app.command()(command)


def main() -> None:
    """Entry point for ``python -m edcbba`` and ``python -m edcbba_cli``."""
    app()
