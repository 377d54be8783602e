"""The results store: the runs table's columns, file modes, and a store that loses no run:
parts deleted, truncated or left unfinished by a crash are moved aside and run again, and
the consolidated tables hold every stored run exactly once."""

from __future__ import annotations

import dataclasses
import errno
import os
import tempfile
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from edcbba import store as store_module
from edcbba.experiment import expand
from edcbba.run import failed_result, run_one
from edcbba.scenario import parse_scenario
from edcbba.store import ResultsStore, normalise_runs

TINY = """
name: tiny
seed: 2
replicates: 4
world:
  agents: {count: 4, placement: chained}
  tasks: {count: 5}
algorithm: {protocol: cbba, bundle_size: 2}
channel: {range_m: 10}
sweep:
  algorithm.protocol: [cbba, ed-cbba]
"""
TABLES = ("runs", "assignments", "worlds", "rounds")


def test_runs_columns_keep_their_order_whichever_part_comes_first():
    failed = pd.DataFrame([{"run_id": "a", "replicate": 0, "error": "x", "error_details": ""}])
    ok = pd.DataFrame(
        [{"run_id": "b", "replicate": 1, "rounds": 3, "error": None, "error_details": None}]
    )
    one = normalise_runs(pd.concat([failed, ok], ignore_index=True))
    other = normalise_runs(pd.concat([ok, failed], ignore_index=True))
    assert list(one.columns) == list(other.columns) == [
        "run_id", "replicate", "rounds", "error", "error_details",
    ]


@pytest.fixture(scope="module")
def batch():
    """A tiny batch's specs and results: one failed run, one run holding no task."""
    sc = parse_scenario(TINY)
    specs = expand(sc)
    results = [run_one(spec) for spec in specs]
    results[3] = failed_result(specs[3], "RuntimeError: injected", "details")
    results[5] = dataclasses.replace(results[5], assignments=[])
    return sc, specs, results


def store_in(folder: Path, batch) -> ResultsStore:
    sc, _, _ = batch
    store = ResultsStore(folder, sc, TINY)
    store.open()
    return store


def write_all(store: ResultsStore, results, size: int) -> None:
    for start in range(0, len(results), size):
        store.write_chunk(results[start : start + size])


def resume(folder: Path, batch, size: int = 3) -> tuple[dict[str, pd.DataFrame], list[str]]:
    """What a resumed batch does: check, run what is not stored (failures again), merge."""
    _, specs, results = batch
    store = store_in(folder, batch)
    checked = store.verify()
    stored = store.completed_ids()
    write_all(store, [r for r in results if r.run["run_id"] not in stored], size)
    return store.consolidate(specs), checked.quarantined


@pytest.fixture(scope="module")
def reference(batch, tmp_path_factory):
    folder = tmp_path_factory.mktemp("reference")
    store = store_in(folder, batch)
    write_all(store, batch[2], size=len(batch[2]))
    return store.consolidate(batch[1])


def assert_same_tables(got, ref):
    for name in TABLES:
        pd.testing.assert_frame_equal(got[name], ref[name], check_dtype=True)
    assert got["runs"]["run_id"].is_unique


def test_a_run_without_assignments_and_a_failed_run_are_stored(batch, reference):
    assert len(reference["runs"]) == len(batch[1])
    assert reference["runs"]["error"].notna().sum() == 1
    assert batch[1][5].run_id not in set(reference["assignments"]["run_id"])


def test_a_chunk_with_a_deleted_part_is_quarantined_and_run_again(batch, reference, tmp_path):
    store = store_in(tmp_path, batch)
    write_all(store, batch[2], size=3)
    victim = sorted((tmp_path / "parts").glob("assignments-*.parquet"))[0]
    chunk = victim.stem.split("-")[1]
    victim.unlink()
    got, moved = resume(tmp_path, batch)
    expected = [f"{t}-{chunk}.parquet" for t in ("worlds", "rounds", "runs")]
    assert sorted(moved) == sorted([*expected, f"chunk-{chunk}.json"])
    assert sorted(p.name for p in (tmp_path / "quarantine").iterdir()) == sorted(moved)
    assert_same_tables(got, reference)


def test_a_truncated_part_is_quarantined_and_run_again(batch, reference, tmp_path):
    store = store_in(tmp_path, batch)
    write_all(store, batch[2], size=3)
    victim = sorted((tmp_path / "parts").glob("runs-*.parquet"))[-1]
    victim.write_bytes(victim.read_bytes()[:100])
    got, moved = resume(tmp_path, batch)
    assert victim.name in moved
    assert_same_tables(got, reference)


def test_failed_chunk_write_leaves_the_folder_as_it_was(batch, tmp_path, monkeypatch):
    store = store_in(tmp_path, batch)
    store.write_chunk(batch[2][:2])
    before = sorted(p.name for p in (tmp_path / "parts").iterdir())
    real = store_module.atomic_write_bytes
    calls = []

    def full_disk(path, data, sync_dir=False):
        calls.append(path)
        if len(calls) == 3:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        real(path, data, sync_dir)

    monkeypatch.setattr(store_module, "atomic_write_bytes", full_disk)
    with pytest.raises(OSError, match="No space left"):
        store.write_chunk(batch[2][2:4])
    assert sorted(p.name for p in (tmp_path / "parts").iterdir()) == before


@pytest.mark.parametrize("umask", [0o022, 0o027, 0o077])
def test_results_files_honour_the_umask(batch, tmp_path, umask, monkeypatch):
    old = os.umask(umask)
    store_module.file_mode.cache_clear()
    try:
        store = store_in(tmp_path, batch)
        store.write_chunk(batch[2][:2])
        store.consolidate(batch[1])
    finally:
        os.umask(old)
        store_module.file_mode.cache_clear()
    files = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert len(files) > 8
    assert {oct(p.stat().st_mode & 0o777) for p in files} == {oct(0o666 & ~umask)}


class Crash(BaseException):
    """A kill between two writes: nothing after it runs, not even cleanups."""


CASES = {
    "size": st.integers(1, 8),
    "crash_after": st.integers(0, 40),
    "damage": st.lists(
        st.tuples(st.sampled_from(["delete", "truncate", "empty"]), st.integers(0, 10**6),
                  st.floats(0, 1)),
        max_size=3,
    ),
}  # fmt: skip
QUICK = settings(
    max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@QUICK
@given(**CASES)
def test_any_crash_then_any_damage_resumes_to_the_same_tables(
    batch, reference, monkeypatch, size, crash_after, damage
):
    crash_damage_resume(batch, reference, monkeypatch, size, crash_after, damage)


@pytest.mark.slow
@settings(QUICK, max_examples=300)
@given(**CASES)
def test_many_crashes_and_damages_resume_to_the_same_tables(
    batch, reference, monkeypatch, size, crash_after, damage
):
    crash_damage_resume(batch, reference, monkeypatch, size, crash_after, damage)


def crash_damage_resume(batch, reference, monkeypatch, size, crash_after, damage):
    """Write the batch in chunks of ``size``, crash after ``crash_after`` part writes,
    delete or cut some parts, resume twice: the tables of an uninterrupted batch."""
    _, _, results = batch
    monkeypatch.setattr(os, "fsync", lambda fd: None)  # durability is not under test here
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        store = store_in(folder, batch)
        real = store_module.atomic_write_bytes
        writes = []

        def dying(path, data, sync_dir=False):
            if path.parent.name == "parts" and len(writes) == crash_after:
                raise Crash
            writes.append(path)
            real(path, data, sync_dir)

        monkeypatch.setattr(store_module, "atomic_write_bytes", dying)
        try:
            write_all(store, results, size)
        except Crash:
            pass
        monkeypatch.setattr(store_module, "atomic_write_bytes", real)
        files = sorted(p for p in (folder / "parts").iterdir() if not p.name.startswith("."))
        damaged = set()
        for action, pick, cut in damage:
            if not files:
                break
            victim = files[pick % len(files)]
            if action == "delete":
                files.remove(victim)
                victim.unlink()
            else:
                data = victim.read_bytes()
                cut_data = b"" if action == "empty" else data[: int(len(data) * cut)]
                if cut_data == data:
                    continue
                victim.write_bytes(cut_data)
            damaged.add(victim.name)
        got, moved = resume(folder, batch)
        assert_same_tables(got, reference)
        assert damaged <= set(moved) | {n for n in damaged if not (folder / "parts" / n).exists()}
        assert not any((folder / "parts" / n).exists() for n in damaged)
        # A second resume finds everything stored and changes nothing.
        again, moved_again = resume(folder, batch)
        assert moved_again == []
        assert_same_tables(again, reference)


def test_a_folder_stored_before_later_keys_existed_is_the_same_scenario(tmp_path):
    import json

    from edcbba.store import StoreConflict

    sc = parse_scenario("name: later\nworld: {agents: {count: 3}, tasks: {count: 4}}\n")
    store = ResultsStore(tmp_path / "r", sc, "name: later\n")
    store.open()
    manifest = tmp_path / "r" / "manifest.json"
    data = json.loads(manifest.read_text())
    resolved = data["resolved_scenario"]
    # What a scenario stored before missions, mobility and heterogeneous teams held.
    for key in ("mission", "events"):
        del resolved[key]
    del resolved["algorithm"]["failure_timeout_s"]
    del resolved["world"]["compatibility"]
    for key in ("mobility", "types", "available_s"):
        del resolved["world"]["agents"][key]
    for key in ("types", "window_s", "earliest_s", "deadline_s"):
        del resolved["world"]["tasks"][key]
    manifest.write_text(json.dumps(data))
    ResultsStore(tmp_path / "r", sc, "name: later\n").check()
    # A key that differs still does.
    resolved["world"]["agents"]["speed_mps"] = 2.0
    manifest.write_text(json.dumps(data))
    with pytest.raises(StoreConflict, match="world.agents.speed_mps"):
        ResultsStore(tmp_path / "r", sc, "name: later\n").check()
