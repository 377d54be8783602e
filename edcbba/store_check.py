"""Which chunks of a results folder are stored, checked before they are trusted.

A chunk is the group of files one ``write_chunk`` leaves in ``DIR/parts/``: one part per
table (``runs``, ``assignments``, ``worlds``, ``rounds``, and ``frames`` in a traced
batch) named ``TABLE-ID.parquet``, then, written last, its manifest ``chunk-ID.json``.
The manifest lists each part's file name, size, SHA-256 and row count, and each run id
with its row count in every table of the chunk. A run counts as stored only when its
chunk's manifest is there and every part it lists is there with that size and that
hash: a part deleted, truncated or altered since makes the whole chunk damaged. A
damaged chunk, or an unfinished one (parts without their manifest and without their
runs part), is moved to ``DIR/quarantine/``; its runs are then not stored and the
batch runs them again.

Folders written before chunk manifests existed hold chunks whose runs part was written
last: such a chunk is accepted when its four parts are there and read whole, and every
run it stores without error has rows in its worlds part.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

#: The tables of every chunk, the runs part last.
TABLES = ("assignments", "worlds", "rounds", "runs")
#: Tables a chunk holds only when its batch asked for them (``frames``: traced;
#: ``tasks`` and ``events``: a mission).
OPTIONAL_TABLES = ("frames", "tasks", "events")
#: The tables of a mission's chunks beyond the four.
MISSION_TABLES = ("tasks", "events")


def chunk_tables(traced: bool, mission: bool = False) -> tuple[str, ...]:
    """The tables a chunk is written with, in writing order, the runs part last."""
    extra = (*(("frames",) if traced else ()), *(MISSION_TABLES if mission else ()))
    return (*TABLES[:-1], *extra, TABLES[-1])


MANIFEST_PREFIX = "chunk-"


@dataclass(frozen=True)
class Chunk:
    """A verified chunk: its id, its part files by table, its runs (id -> stored ok)."""

    id: str
    files: dict[str, Path]
    runs: dict[str, bool] = field(default_factory=dict)


@dataclass
class Verified:
    """What a check of ``parts/`` found: the chunks to trust and the files moved aside."""

    chunks: list[Chunk] = field(default_factory=list)
    quarantined: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)


def sha256(path: Path) -> str:
    """The SHA-256 of a file, read in blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def part_entry(name: str, data: bytes, frame: pd.DataFrame) -> dict[str, Any]:
    """A part's line in its chunk manifest."""
    return {
        "file": name,
        "bytes": len(data),
        "sha256": hashlib.sha256(data).hexdigest(),
        "rows": len(frame),
    }


def chunk_manifest(chunk: str, entries: dict[str, dict[str, Any]], frames: dict[str, Any]) -> dict:
    """The manifest of a chunk: its parts and, per run id, its row count in each table."""
    runs = frames["runs"]
    failed = runs["error"].notna() if "error" in runs else pd.Series(False, index=runs.index)
    per_run: dict[str, dict[str, Any]] = {
        rid: {"ok": not bad} for rid, bad in zip(runs["run_id"], failed, strict=True)
    }
    for table in (t for t in entries if t != "runs"):
        counts = frames[table]["run_id"].value_counts() if len(frames[table]) else {}
        for rid, entry in per_run.items():
            entry[table] = int(counts.get(rid, 0))
    return {"chunk": chunk, "parts": entries, "runs": per_run}


def _group(parts: Path) -> dict[str, dict[str, Path]]:
    """The files of ``parts/`` by chunk id: table name (or ``manifest``) -> path."""
    groups: dict[str, dict[str, Path]] = {}
    for path in sorted(parts.iterdir()):
        if path.name.startswith("."):
            continue  # a temporary file of an interrupted write: never read
        stem, _, suffix = path.name.partition(".")
        kind, _, chunk = stem.partition("-")
        if suffix == "json" and path.name.startswith(MANIFEST_PREFIX):
            kind = "manifest"
        elif suffix != "parquet" or kind not in (*TABLES, *OPTIONAL_TABLES):
            kind, chunk = "other", path.name
        groups.setdefault(chunk, {})[kind] = path
    return groups


def _check_manifest(chunk: str, files: dict[str, Path]) -> tuple[Chunk | None, str]:
    """A chunk with its manifest: every listed part there, with its size and hash."""
    try:
        manifest = json.loads(files["manifest"].read_text())
        parts = {table: manifest["parts"][table] for table in TABLES}
        parts.update({t: manifest["parts"][t] for t in OPTIONAL_TABLES if t in manifest["parts"]})
        runs = {rid: bool(entry["ok"]) for rid, entry in manifest["runs"].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        return None, f"unreadable manifest ({type(exc).__name__})"
    paths = {}
    for table, entry in parts.items():
        path = files["manifest"].parent / str(entry.get("file"))
        if not path.is_file():
            return None, f"{path.name} missing"
        size = path.stat().st_size
        if size != entry.get("bytes"):
            return None, f"{path.name} has {size} of {entry.get('bytes')} bytes"
        if sha256(path) != entry.get("sha256"):
            return None, f"{path.name} altered"
        paths[table] = path
    return Chunk(chunk, paths, runs), ""


def _check_legacy(chunk: str, files: dict[str, Path]) -> tuple[Chunk | None, str]:
    """A chunk written before chunk manifests: all four parts there and readable."""
    missing = [t for t in TABLES if t not in files]
    if "runs" not in files:
        return None, "unfinished (no runs part, no manifest)"
    if missing:
        return None, f"{', '.join(f'{t}-{chunk}.parquet' for t in missing)} missing"
    frames = {}
    for table in TABLES:
        try:
            frames[table] = pd.read_parquet(files[table])
        except Exception as exc:  # noqa: BLE001 - any reader error means a damaged part
            return None, f"{files[table].name} unreadable ({type(exc).__name__})"
    runs = frames["runs"]
    if "run_id" not in runs:
        return None, f"{files['runs'].name} has no run_id column"
    failed = runs["error"].notna() if "error" in runs else pd.Series(False, index=runs.index)
    ok = dict(zip(runs["run_id"], ~failed, strict=True))
    with_world = set(frames["worlds"].get("run_id", pd.Series(dtype=str)))
    lacking = [rid for rid, good in ok.items() if good and rid not in with_world]
    if lacking:
        return None, f"{files['worlds'].name} lacks {len(lacking)} run(s)"
    return Chunk(chunk, {t: files[t] for t in TABLES}, {r: bool(g) for r, g in ok.items()}), ""


def quarantine(root: Path, files: list[Path]) -> list[str]:
    """Move files to ``root/quarantine/`` (never over another); their names there."""
    target = root / "quarantine"
    target.mkdir(exist_ok=True)
    moved = []
    for path in files:
        dest = target / path.name
        n = 1
        while dest.exists():
            dest = target / f"{path.name}.{n}"
            n += 1
        shutil.move(str(path), dest)
        moved.append(dest.name)
    return moved


def verify(root: Path) -> Verified:
    """Check every chunk in ``root/parts``; quarantine the damaged and the unfinished."""
    out = Verified()
    parts = root / "parts"
    if not parts.is_dir():
        return out
    for chunk, files in _group(parts).items():
        if "other" in files:
            continue  # not a part of this store: left where it is
        check = _check_manifest if "manifest" in files else _check_legacy
        found, reason = check(chunk, files)
        if found is not None:
            out.chunks.append(found)
            continue
        out.reasons.append(f"chunk {chunk}: {reason}")
        out.quarantined += quarantine(root, list(files.values()))
    return out
