"""Where the commands print: results to stdout, errors to stderr."""

from __future__ import annotations

from typing import NoReturn

import typer
from rich.console import Console

console = Console()
# Piped output (logs, CI) gets a width the summary table fits in, not rich's 80.
if not console.is_terminal:
    console = Console(width=120)
errors = Console(stderr=True)


def fail(message: str) -> NoReturn:
    """Print ``error: message`` on stderr and exit with code 2 (bad input)."""
    # The message may hold brackets (lists of values): never read it as markup.
    errors.print(f"error: {message}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(code=2)
