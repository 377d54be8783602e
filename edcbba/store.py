"""The results folder: resumable, loss-free, and readable at any moment.

Layout of ``DIR``::

    scenario.yaml        the scenario as given
    manifest.json        package version, seed, the resolved scenario, run counts, times
    parts/               one group of files per finished chunk of runs
    runs.parquet         consolidated tables (identifiers, parameters, measures)
    assignments.parquet
    worlds.parquet
    rounds.parquet

Every file is written under a temporary name and renamed into place, so a reader (or a
resumed batch) never sees half a file. A chunk's ``runs`` part is written last: a run
counts as stored once its row is in a runs part, and the other parts of a chunk that
died before that are ignored. Running the same scenario into the same folder skips the
run ids already stored; a run that failed is tried again. A different scenario is
refused unless forced, in which case the old contents are moved aside, not deleted.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import tempfile
import uuid
from collections.abc import Sequence
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import pandas as pd

from edcbba.run import RunResult, RunSpec
from edcbba.scenario import Scenario
from edcbba.schema import ERROR_COLUMNS, RUN_DTYPES, TABLE_COLUMNS, table_columns

#: Column names of the fixed-column tables.
COLUMNS = {name: table_columns(name) for name in TABLE_COLUMNS}
_ERROR_COLUMNS = tuple(c.name for c in ERROR_COLUMNS)


def normalise_runs(frame: pd.DataFrame) -> pd.DataFrame:
    """Give the known columns of a runs table their fixed types and a fixed order.

    A failed run's row has no measures, so parts concatenated with a failure first
    would put the error columns before the measures; they always go last.
    """
    types = {c: t for c, t in RUN_DTYPES.items() if c in frame.columns}
    last = [c for c in _ERROR_COLUMNS if c in frame.columns]
    order = [c for c in frame.columns if c not in last] + last
    return frame.astype(types)[order]


class StoreConflict(RuntimeError):
    """The results folder holds runs of another scenario."""


def package_version() -> str:
    """The installed version of this project."""
    try:
        return version("edcbba")
    except PackageNotFoundError:
        return "unknown"


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that no reader ever sees a partial file."""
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


def atomic_write_parquet(path: Path, frame: pd.DataFrame) -> None:
    """Write a table to ``path`` under a temporary name, then rename it into place."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        frame.to_parquet(tmp, index=False)
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def tables(results: Sequence[RunResult]) -> dict[str, pd.DataFrame]:
    """The four tidy tables of some runs."""
    frames = {"runs": normalise_runs(pd.DataFrame([r.run for r in results]))}
    for name in ("assignments", "worlds", "rounds"):
        rows = [row for r in results for row in getattr(r, "world" if name == "worlds" else name)]
        frames[name] = pd.DataFrame(rows, columns=COLUMNS[name])
    return frames


def _canonical(scenario: Scenario) -> dict[str, Any]:
    return json.loads(scenario.model_dump_json())


def _differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    if isinstance(old, dict) and isinstance(new, dict):
        keys = sorted(set(old) | set(new))
        out: list[str] = []
        for key in keys:
            out += _differences(old.get(key), new.get(key), f"{prefix}{key}.")
        return out
    return [] if old == new else [prefix.rstrip(".")]


class ResultsStore:
    """A results folder being written by one batch (the only writer)."""

    def __init__(self, out_dir: str | Path, scenario: Scenario, scenario_text: str) -> None:
        self.dir = Path(out_dir)
        self.parts = self.dir / "parts"
        self.scenario = scenario
        self.scenario_text = scenario_text

    # Opening -----------------------------------------------------------------

    def check(self) -> None:
        """Refuse a folder holding another scenario's runs (nothing is changed).

        Raises:
            StoreConflict: naming the keys that differ.
        """
        manifest = self.dir / "manifest.json"
        if not manifest.exists():
            if self.parts.exists() and any(self.parts.iterdir()):
                raise StoreConflict(f"{self.dir}: holds result parts but no manifest.json")
            return
        try:
            stored = json.loads(manifest.read_text())["resolved_scenario"]
        except (OSError, ValueError, KeyError) as exc:
            raise StoreConflict(f"{manifest}: unreadable manifest ({exc})") from None
        diff = _differences(stored, _canonical(self.scenario))
        if diff:
            raise StoreConflict(
                f"{self.dir} holds runs of a different scenario (differs at: "
                f"{', '.join(diff[:8])}{' ...' if len(diff) > 8 else ''}); "
                "use another --out, or --force to move the old results aside and start afresh"
            )

    def open(self, force: bool = False) -> None:
        """Prepare the folder; with ``force``, move a conflicting old one aside first."""
        try:
            self.check()
        except StoreConflict:
            if not force:
                raise
            stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
            aside = self.dir.parent / f"{self.dir.name}.superseded-{stamp}"
            shutil.move(str(self.dir), aside)
        self.parts.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(self.dir / "scenario.yaml", self.scenario_text.encode("utf-8"))
        self._write_manifest(runs=None)

    def _write_manifest(self, runs: dict[str, int] | None) -> None:
        manifest = {
            "package": "edcbba",
            "version": package_version(),
            "scenario": self.scenario.name,
            "seed": self.scenario.seed,
            "written_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "python": platform.python_version(),
            "resolved_scenario": _canonical(self.scenario),
        }
        if runs is not None:
            manifest.update(runs)
        atomic_write_bytes(
            self.dir / "manifest.json", json.dumps(manifest, indent=2).encode("utf-8")
        )

    # Writing -----------------------------------------------------------------

    def write_chunk(self, results: Sequence[RunResult]) -> None:
        """Store finished runs: the other tables' parts first, the runs part last."""
        if not results:
            return
        part = f"{uuid.uuid4().hex[:12]}"
        frames = tables(results)
        for name in ("assignments", "worlds", "rounds"):
            frame = frames[name].assign(_part=part)
            atomic_write_parquet(self.parts / f"{name}-{part}.parquet", frame)
        atomic_write_parquet(
            self.parts / f"runs-{part}.parquet", frames["runs"].assign(_part=part)
        )

    # Reading -----------------------------------------------------------------

    def _read_parts(self, name: str) -> pd.DataFrame:
        files = sorted(self.parts.glob(f"{name}-*.parquet")) if self.parts.exists() else []
        frames = [pd.read_parquet(f) for f in files]
        frames = [f for f in frames if not f.empty]
        if not frames:
            return pd.DataFrame()
        return pd.concat(frames, ignore_index=True)

    def _chosen_runs(self) -> pd.DataFrame:
        """One row per run id: a success if there is one (the first stored), else a failure."""
        runs = self._read_parts("runs")
        if runs.empty:
            return runs
        failed = runs["error"].notna() if "error" in runs else pd.Series(False, index=runs.index)
        runs = runs.assign(_failed=failed).sort_values("_failed", kind="stable")
        return runs.drop_duplicates("run_id", keep="first").drop(columns="_failed")

    def completed_ids(self) -> set[str]:
        """Run ids stored without error."""
        runs = self._chosen_runs()
        if runs.empty:
            return set()
        ok = runs["error"].isna() if "error" in runs else pd.Series(True, index=runs.index)
        return set(runs.loc[ok, "run_id"])

    def consolidate(self, specs: Sequence[RunSpec]) -> dict[str, pd.DataFrame]:
        """Write the four tables from the parts, in batch order, one row per run."""
        order = {spec.run_id: spec.index for spec in specs}
        runs = self._chosen_runs()
        out: dict[str, pd.DataFrame] = {}
        if runs.empty:
            runs = pd.DataFrame(columns=["run_id"])
        runs = runs[runs["run_id"].isin(order)]
        runs = runs.assign(_order=runs["run_id"].map(order)).sort_values("_order", kind="stable")
        chosen = dict(zip(runs["run_id"], runs.get("_part", pd.Series(dtype=str)), strict=True))
        out["runs"] = normalise_runs(
            runs.drop(columns=["_order", "_part"], errors="ignore").reset_index(drop=True)
        )
        for name in ("assignments", "worlds", "rounds"):
            frame = self._read_parts(name)
            if frame.empty:
                out[name] = pd.DataFrame(columns=COLUMNS[name])
                continue
            keep = frame["run_id"].map(chosen) == frame["_part"]
            frame = frame[keep]
            frame = frame.assign(_order=frame["run_id"].map(order)).sort_values(
                "_order", kind="stable"
            )
            out[name] = frame.drop(columns=["_order", "_part"]).reset_index(drop=True)
        for name, frame in out.items():
            atomic_write_parquet(self.dir / f"{name}.parquet", frame)
        n_failed = int(out["runs"]["error"].notna().sum()) if "error" in out["runs"] else 0
        self._write_manifest(
            {"runs": len(out["runs"]), "failed": n_failed, "planned": len(specs)}
        )
        return out
