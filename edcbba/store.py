"""The results folder: resumable, loss-free, and readable at any moment.

Layout of ``DIR``::

    scenario.yaml        the scenario as given
    manifest.json        package version, seed, the resolved scenario, run counts, times
    parts/               one group of files per finished chunk of runs, its manifest last
    quarantine/          parts found damaged or unfinished on resume (never deleted)
    runs.parquet         consolidated tables (identifiers, parameters, measures)
    assignments.parquet
    worlds.parquet
    rounds.parquet
    frames.parquet       only after a traced batch (``--trace``): one row per frame and receiver
    tasks.parquet        only for a mission: one row per task
    events.parquet       only for a mission: one row per event

Every file is written under a temporary name and renamed into place, so a reader (or a
resumed batch) never sees half a file; files get the mode the umask gives (not
``mkstemp``'s 0600). A chunk's manifest is written last and lists its parts with their
sizes and hashes: a run counts as stored once its chunk's manifest is there and every
part it lists checks (:mod:`edcbba.store_check`). A resume checks every chunk first and
moves the damaged ones to ``quarantine/``, so their runs are run again; the consolidated
tables hold every stored run exactly once. Running the same scenario into the same
folder skips the run ids already stored; a run that failed is tried again. A different
scenario is refused unless forced, in which case the old contents are moved aside, not
deleted.

A traced store (``trace=True``) writes a ``frames`` part with every chunk and counts a
run as stored only in a chunk that has one, so resuming a batch with ``--trace`` in a
folder first run without it runs the untraced runs again; an untraced store ignores
the ``frames`` parts, and its consolidation removes a ``frames.parquet`` left there
(the parts keep the rows).
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import os
import platform
import shutil
import tempfile
import threading
import uuid
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd

from edcbba.run import RunResult, RunSpec
from edcbba.scenario import Scenario
from edcbba.scenario_hetero import ordered_types
from edcbba.scenario_mobility import MobilityConfig
from edcbba.schema import ERROR_COLUMNS, RUN_DTYPES, TABLE_COLUMNS, table_columns
from edcbba.spec import LATER_DEFAULTS
from edcbba.store_check import (
    MISSION_TABLES,
    Chunk,
    Verified,
    chunk_manifest,
    chunk_tables,
    part_entry,
    verify,
)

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
    """This project's version (`edcbba.__version__`)."""
    import edcbba

    return edcbba.__version__


def _read_umask() -> int:
    """The process's umask, read without changing it where the kernel tells it."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:  # set and restore at once, so no other thread sees a 0 umask
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


_UMASK_LOCK = threading.Lock()


@functools.cache
def file_mode() -> int:
    """The mode a new file gets under this process's umask (read once)."""
    return 0o666 & ~_read_umask()


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: Path, data: bytes, sync_dir: bool = False) -> None:
    """Write ``data`` to ``path`` so that no reader ever sees a partial file.

    The file gets the mode the umask gives. With ``sync_dir`` the folder is synced after
    the rename, making it (and every rename before it there) durable. On any error the
    temporary file is removed and ``path`` is left as it was.
    """
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            os.fchmod(handle.fileno(), file_mode())
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    if sync_dir:
        _fsync_dir(path.parent)


def parquet_bytes(frame: pd.DataFrame) -> bytes:
    """A table as the bytes of a parquet file."""
    buffer = io.BytesIO()
    frame.to_parquet(buffer, index=False)
    return buffer.getvalue()


def atomic_write_parquet(path: Path, frame: pd.DataFrame) -> None:
    """Write a table to ``path`` under a temporary name, then rename it into place."""
    atomic_write_bytes(path, parquet_bytes(frame))


#: Column types of frames.parquet.
FRAME_DTYPES = {c.name: c.dtype for c in TABLE_COLUMNS["frames"]}
#: Column types of the mission tables (the others keep the types their rows have).
TABLE_DTYPES = {
    name: {c.name: c.dtype for c in TABLE_COLUMNS[name]} if name in MISSION_TABLES else {}
    for name in TABLE_COLUMNS
}


def tables(
    results: Sequence[RunResult], traced: bool = False, mission: bool = False
) -> dict[str, pd.DataFrame]:
    """The four tidy tables of some runs; ``frames`` if traced; a mission's two more."""
    frames = {"runs": normalise_runs(pd.DataFrame([r.run for r in results]))}
    for name in ("assignments", "worlds", "rounds", *(MISSION_TABLES if mission else ())):
        rows = [row for r in results for row in getattr(r, "world" if name == "worlds" else name)]
        frames[name] = pd.DataFrame(rows, columns=COLUMNS[name]).astype(TABLE_DTYPES[name])
    if traced:
        rows = [row for r in results for row in r.frames]
        frames["frames"] = pd.DataFrame(rows, columns=COLUMNS["frames"]).astype(FRAME_DTYPES)
    return frames


def _canonical(scenario: Scenario) -> dict[str, Any]:
    return ordered_types(json.loads(scenario.model_dump_json()))


def _differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    if isinstance(old, dict) and isinstance(new, dict):
        keys = sorted(set(old) | set(new))
        out: list[str] = []
        for key in keys:
            if key not in old and _LATER.get(f"{prefix}{key}", _ABSENT) == new[key]:
                continue  # a key added later, at the value that means "as before"
            out += _differences(old.get(key), new.get(key), f"{prefix}{key}.")
        return out
    return [] if old == new else [prefix.rstrip(".")]


_ABSENT = object()
#: Dotted key -> the value a scenario stored before the key existed meant.
_LATER = {
    ".".join(path): default for path, default in LATER_DEFAULTS
} | {
    "world.agents.mobility": json.loads(MobilityConfig().model_dump_json()),
}


class ResultsStore:
    """A results folder being written by one batch (the only writer)."""

    def __init__(
        self, out_dir: str | Path, scenario: Scenario, scenario_text: str, trace: bool = False
    ) -> None:
        self.dir = Path(out_dir)
        self.parts = self.dir / "parts"
        self.scenario = scenario
        self.scenario_text = scenario_text
        self.trace = trace
        self.mission = scenario.mission is not None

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
        created = [p for p in (self.parts, self.dir, *self.dir.parents) if not p.exists()]
        try:
            self.parts.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(self.dir / "scenario.yaml", self.scenario_text.encode("utf-8"))
            self._write_manifest(runs=None)
        except OSError:
            # A folder this call made is removed again: a failed open leaves nothing.
            if self.dir in created:
                for name in ("scenario.yaml", "manifest.json"):
                    (self.dir / name).unlink(missing_ok=True)
            for folder in created:
                with contextlib.suppress(OSError):
                    folder.rmdir()
            raise

    def _write_manifest(self, runs: dict[str, int] | None) -> None:
        manifest = {
            "package": "edcbba",
            "version": package_version(),
            "scenario": self.scenario.name,
            "seed": self.scenario.seed,
            "written_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "python": platform.python_version(),
            "resolved_scenario": _canonical(self.scenario),
            "traced": self.trace,
        }
        if runs is not None:
            manifest.update(runs)
        atomic_write_bytes(
            self.dir / "manifest.json", json.dumps(manifest, indent=2).encode("utf-8"), True
        )

    # Writing -----------------------------------------------------------------

    def write_chunk(self, results: Sequence[RunResult]) -> None:
        """Store finished runs: one part per table, then the chunk's manifest.

        On an error (a full disk, say) the parts this call wrote are removed again, so
        the folder holds what it held before, and the error is raised. A process killed
        in the middle leaves an unfinished chunk, which the next check moves aside.
        """
        if not results:
            return
        checked = self._verified()  # before this chunk's files exist, so it is listed once
        chunk = uuid.uuid4().hex[:12]
        frames = tables(results, self.trace, self.mission)
        entries: dict[str, dict[str, Any]] = {}
        written: list[Path] = []
        try:
            for name in chunk_tables(self.trace, self.mission):
                path = self.parts / f"{name}-{chunk}.parquet"
                data = parquet_bytes(frames[name].assign(_part=chunk))
                atomic_write_bytes(path, data)
                written.append(path)
                entries[name] = part_entry(path.name, data, frames[name])
            manifest = chunk_manifest(chunk, entries, frames)
            atomic_write_bytes(
                self.parts / f"chunk-{chunk}.json", json.dumps(manifest).encode("utf-8"), True
            )
        except Exception:
            for path in written:
                path.unlink(missing_ok=True)
            raise
        runs = {rid: entry["ok"] for rid, entry in manifest["runs"].items()}
        files = {name: self.parts / entries[name]["file"] for name in entries}
        checked.chunks.append(Chunk(chunk, files, runs))

    # Reading -----------------------------------------------------------------

    def verify(self) -> Verified:
        """Check every stored chunk; move the damaged and unfinished to ``quarantine/``."""
        self._checked = verify(self.dir)
        return self._checked

    def _verified(self) -> Verified:
        if getattr(self, "_checked", None) is None:
            self.verify()
        return self._checked

    def _usable(self) -> list[Chunk]:
        """The checked chunks this store reads: all, or (traced) those with frames."""
        chunks = self._verified().chunks
        return [c for c in chunks if "frames" in c.files] if self.trace else chunks

    def _chosen(self) -> dict[str, str]:
        """Run id -> the chunk whose rows are kept: the first success, else the first failure."""
        chosen: dict[str, str] = {}
        failed: set[str] = set()
        for chunk in sorted(self._usable(), key=lambda c: c.id):
            for rid, ok in chunk.runs.items():
                if rid not in chosen or (ok and rid in failed):
                    chosen[rid] = chunk.id
                    failed.discard(rid)
                    if not ok:
                        failed.add(rid)
        return chosen

    def completed_ids(self) -> set[str]:
        """Run ids stored without error, in chunks that checked."""
        return {rid for c in self._usable() for rid, ok in c.runs.items() if ok}

    def _read(self, name: str, chosen: dict[str, str], order: dict[str, int]) -> pd.DataFrame:
        """One table: the chosen chunk's rows of every planned run, in batch order."""
        frames = []
        for chunk in self._verified().chunks:
            keep = {rid for rid, cid in chosen.items() if cid == chunk.id and rid in order}
            if not keep:
                continue
            frame = pd.read_parquet(chunk.files[name])
            frames.append(frame[frame["run_id"].isin(keep)].drop(columns="_part", errors="ignore"))
        frames = [f for f in frames if not f.empty]
        if not frames:
            return pd.DataFrame(columns=COLUMNS.get(name, ["run_id"]))
        frame = pd.concat(frames, ignore_index=True)
        frame = frame.assign(_order=frame["run_id"].map(order))
        return frame.sort_values("_order", kind="stable").drop(columns="_order")

    def consolidate(self, specs: Sequence[RunSpec]) -> dict[str, pd.DataFrame]:
        """Write the four tables (and frames, traced) from the checked parts, in batch order."""
        order = {spec.run_id: spec.index for spec in specs}
        chosen = self._chosen()
        out = {"runs": normalise_runs(self._read("runs", chosen, order).reset_index(drop=True))}
        extra = (*(("frames",) if self.trace else ()), *(MISSION_TABLES if self.mission else ()))
        for name in ("assignments", "worlds", "rounds", *extra):
            out[name] = self._read(name, chosen, order).reset_index(drop=True)
            if name in MISSION_TABLES:
                out[name] = out[name].astype(TABLE_DTYPES[name])
        if "frames" in out:
            out["frames"] = out["frames"].astype(FRAME_DTYPES)
        else:
            (self.dir / "frames.parquet").unlink(missing_ok=True)
        for name, frame in out.items():
            atomic_write_parquet(self.dir / f"{name}.parquet", frame)
        n_failed = int(out["runs"]["error"].notna().sum()) if "error" in out["runs"] else 0
        self._write_manifest({"runs": len(out["runs"]), "failed": n_failed, "planned": len(specs)})
        return out
