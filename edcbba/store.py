"""The results folder: parquet tables, the scenario it came from, and a manifest.

Files are written to a temporary name and renamed into place, so a reader never sees a
half-written table.
"""

from __future__ import annotations

import json
import os
import platform
import tempfile
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import pandas as pd

from edcbba.run import RunResult
from edcbba.scenario import Scenario

TABLES = ("runs", "assignments", "worlds", "rounds")


def package_version() -> str:
    """The installed version of this project."""
    try:
        return version("edcbba")
    except PackageNotFoundError:
        return "unknown"


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _atomic_write_parquet(path: Path, frame: pd.DataFrame) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        frame.to_parquet(tmp, index=False)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def tables(results: list[RunResult]) -> dict[str, pd.DataFrame]:
    """The four tidy tables of a batch."""
    return {
        "runs": pd.DataFrame([r.run for r in results]),
        "assignments": pd.DataFrame(
            [row for r in results for row in r.assignments],
            columns=["run_id", "agent", "order", "task", "bid"],
        ),
        "worlds": pd.DataFrame(
            [row for r in results for row in r.world], columns=["run_id", "kind", "id", "x", "y"]
        ),
        "rounds": pd.DataFrame(
            [row for r in results for row in r.rounds],
            columns=["run_id", "round", "broadcasts", "changed_agents"],
        ),
    }


def write_results(
    out_dir: str | Path, scenario: Scenario, scenario_text: str, results: list[RunResult]
) -> dict[str, Path]:
    """Write a batch's tables, its scenario and a manifest into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    for name, frame in tables(results).items():
        path = out / f"{name}.parquet"
        _atomic_write_parquet(path, frame)
        written[name] = path
    _atomic_write_bytes(out / "scenario.yaml", scenario_text.encode("utf-8"))
    manifest = {
        "package": "edcbba",
        "version": package_version(),
        "scenario": scenario.name,
        "seed": scenario.seed,
        "runs": len(results),
        "written_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "python": platform.python_version(),
    }
    _atomic_write_bytes(out / "manifest.json", json.dumps(manifest, indent=2).encode("utf-8"))
    written["scenario"] = out / "scenario.yaml"
    written["manifest"] = out / "manifest.json"
    return written
