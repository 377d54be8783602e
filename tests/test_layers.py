"""The layers import downwards only: netsim < edcbba < analysis, studies < edcbba_cli.

``edcbba`` never imports the command line or the reports (its ``__main__`` is the entry
point of ``python -m edcbba`` and nothing imports it); ``analysis`` reads results files
and never simulates.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]


def imported(path: Path) -> set[str]:
    """Every module a file imports, anywhere in it (function-level imports included)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module)
    return names


def offending(package: str, forbidden: tuple[str, ...], skip: tuple[str, ...] = ()) -> dict:
    found = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        if path.name in skip:
            continue
        bad = {
            name for name in imported(path)
            if any(name == f or name.startswith(f + ".") for f in forbidden)
        }  # fmt: skip
        if bad:
            found[str(path.relative_to(ROOT))] = sorted(bad)
    return found


@pytest.mark.parametrize(
    ("package", "forbidden", "skip"),
    [
        ("netsim", ("edcbba", "analysis", "studies", "edcbba_cli"), ()),
        ("edcbba", ("analysis", "studies", "edcbba_cli"), ("__main__.py",)),
        ("analysis", ("simpy", "netsim", "edcbba.run", "studies", "edcbba_cli"), ()),
        ("studies", ("edcbba_cli",), ()),
    ],
)
def test_no_import_runs_up_the_layers(package, forbidden, skip):
    assert offending(package, forbidden, skip) == {}


def test_edcbba_main_is_the_command_line():
    assert "edcbba_cli.app" in imported(ROOT / "edcbba" / "__main__.py")
