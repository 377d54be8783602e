"""Dependencies point one way: netsim <- edcbba <- the CLI and analysis; edcbba.core is pure.

Read from the source (every import statement, at any depth, of every module), so a lazy
import inside a function counts as much as one at the top.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]


def _imports(package: str) -> dict[str, set[str]]:
    """Module path -> the top-level and full names it imports."""
    found: dict[str, set[str]] = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        names: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module)
        found[str(path.relative_to(ROOT))] = names
    return found


def _offenders(package: str, forbidden: tuple[str, ...], allowed: tuple[str, ...] = ()):
    return {
        module: sorted(n for n in names if n.split(".")[0] in forbidden or n in forbidden)
        for module, names in _imports(package).items()
        if module not in allowed
        and any(n.split(".")[0] in forbidden or n in forbidden for n in names)
    }


def test_netsim_knows_nothing_of_tasks_bids_or_reports():
    assert _offenders("netsim", ("edcbba", "edcbba_cli", "analysis", "studies")) == {}


def test_edcbba_never_imports_the_layers_above_it():
    # ``python -m edcbba`` is the one way in from above: nothing imports __main__.
    above = ("edcbba_cli", "analysis", "studies")
    assert _offenders("edcbba", above, allowed=("edcbba/__main__.py",)) == {}


def test_analysis_reads_results_and_runs_nothing():
    assert _offenders("analysis", ("simpy", "netsim", "edcbba_cli", "studies")) == {}
    runners = {"edcbba.run", "edcbba.simulate", "edcbba.sync", "edcbba.asyncmode"}
    assert {m: n & runners for m, n in _imports("analysis").items() if n & runners} == {}


def test_core_imports_only_numpy_and_itself():
    core = {m: n for m, n in _imports("edcbba").items() if m.startswith("edcbba/core/")}
    outside = {
        m: sorted(n for n in names if n.startswith("edcbba") and not n.startswith("edcbba.core"))
        for m, names in core.items()
    }
    assert {m: n for m, n in outside.items() if n} == {}
    heavy = ("simpy", "netsim", "pandas", "networkx", "pydantic", "yaml")
    assert {m: sorted(n for n in names if n.split(".")[0] in heavy) for m, names in core.items()
            if any(n.split(".")[0] in heavy for n in names)} == {}  # fmt: skip


@pytest.mark.parametrize(
    ("module", "absent"),
    [
        ("edcbba.core", ("simpy", "netsim", "pandas")),
        ("netsim", ("edcbba", "analysis", "pandas")),
        ("edcbba.run", ("analysis", "edcbba_cli", "matplotlib")),
    ],
)
def test_importing_a_layer_loads_nothing_above_it(module, absent):
    code = (
        f"import sys, {module}\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {absent!r}))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    ).stdout.strip()
    assert out == "[]"


def test_studies_sit_below_the_command_line():
    assert _offenders("studies", ("edcbba_cli",)) == {}


def test_python_m_edcbba_is_the_command_line():
    assert "edcbba_cli.app" in _imports("edcbba")["edcbba/__main__.py"]
