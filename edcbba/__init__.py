"""CBBA and ED-CBBA agents on a simulated radio network: scenarios, runs, results.

The pure algorithm is in :mod:`edcbba.core`; this package adds the protocols, the SimPy
drivers, the scenario schema, one run (spec -> simulate -> measure), batches and the
results store (the command line is :mod:`edcbba_cli`; `docs/DESIGN.md` maps every
module). Its exports load on first use, so that importing :mod:`edcbba.core` alone stays pure.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Outcome": "edcbba.outcome",
    "RunResult": "edcbba.measure",
    "RunSpec": "edcbba.spec",
    "measure": "edcbba.measure",
    "run_one": "edcbba.run",
    "simulate": "edcbba.simulate",
    "Scenario": "edcbba.scenario",
    "ScenarioError": "edcbba.scenario",
    "load_scenario": "edcbba.scenario",
    "parse_scenario": "edcbba.scenario",
    "expand": "edcbba.experiment",
    "run_scenario": "edcbba.api",
    "Results": "edcbba.results",
    "load_results": "edcbba.results",
}

__all__ = sorted([*_EXPORTS, "__version__"])

#: The version, read on first use of ``edcbba.__version__`` and kept.
_version: str | None = None


def _read_version() -> str:
    """The installed distribution's version, else the one in the source tree's pyproject."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("edcbba")
    except PackageNotFoundError:
        pass
    import tomllib
    from pathlib import Path

    try:
        with (Path(__file__).parents[1] / "pyproject.toml").open("rb") as handle:
            return str(tomllib.load(handle)["project"]["version"])
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        return "unknown"


def __getattr__(name: str) -> Any:
    global _version
    if name == "__version__":
        if _version is None:
            _version = _read_version()
        return _version
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'edcbba' has no attribute {name!r}")
