"""``edcbba run`` when the file system, the network or a signal gets in the way: one line,
exit 2, nothing created; damaged parts quarantined and run again; SIGTERM and SIGHUP act as
Ctrl-C (workers stopped, exit 130, resumable); exit 1 when runs failed."""

from __future__ import annotations

import errno
import glob
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from edcbba import experiment
from edcbba import store as store_module
from edcbba_cli.app import app

SMALL = """
name: small
seed: 4
replicates: {replicates}
world:
  agents: {{count: 6, placement: chained}}
  tasks: {{count: 8}}
algorithm: {{protocol: cbba, bundle_size: 2}}
channel: {{range_m: 10, loss: {{model: bernoulli, p: 0.2}}}}
sweep:
  algorithm.protocol: [cbba, ed-cbba]
"""
TABLES = ("runs", "assignments", "worlds", "rounds")
INTERRUPTED = "interrupted: run the same command again to resume"


def edcbba(*args: str, timeout: float = 120) -> tuple[subprocess.CompletedProcess, float]:
    started = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "edcbba", *args], capture_output=True, text=True, timeout=timeout
    )
    return proc, time.monotonic() - started


def read(folder: Path) -> dict[str, pd.DataFrame]:
    frames = {name: pd.read_parquet(folder / f"{name}.parquet") for name in TABLES}
    frames["runs"] = frames["runs"].drop(columns=["wall_time_s"])
    return frames


def assert_same(a, b) -> None:
    for name in TABLES:
        pd.testing.assert_frame_equal(a[name], b[name], check_dtype=True)
    assert a["runs"]["run_id"].is_unique


def assert_one_line_error(proc, elapsed: float, *fragments: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert elapsed < 5, f"took {elapsed:.1f} s"
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    for fragment in fragments:
        assert fragment in lines[0]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    root = tmp_path_factory.mktemp("failures")
    path = root / "small.yaml"
    path.write_text(SMALL.format(replicates=6))
    proc, _ = edcbba("run", str(path), "--out", str(root / "ref"), "--workers", "1", "--quiet")
    assert proc.returncode == 0, proc.stderr
    return path, read(root / "ref")


# The file system ------------------------------------------------------------------------


def test_out_under_a_regular_file(small, tmp_path):
    path, _ = small
    (tmp_path / "plain").write_text("x")
    proc, elapsed = edcbba("run", str(path), "--out", str(tmp_path / "plain" / "res"))
    assert_one_line_error(proc, elapsed, "plain", "is a file, not a folder")


@pytest.mark.parametrize(
    ("code", "shown"), [(errno.EROFS, "EROFS"), (errno.EACCES, "EACCES"), (errno.ENOSPC, "ENOSPC")]
)
def test_an_unwritable_target_creates_nothing(small, tmp_path, monkeypatch, code, shown):
    path, _ = small

    def refuse(target, data, sync_dir=False):
        raise OSError(code, os.strerror(code), str(target))

    monkeypatch.setattr(store_module, "atomic_write_bytes", refuse)
    out = tmp_path / "new" / "res"
    result = CliRunner().invoke(app, ["run", str(path), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 2
    assert shown in result.stderr and str(out) in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize(("readonly", "shown"), [(True, "EROFS"), (False, "EACCES")])
def test_a_folder_that_cannot_be_written_is_refused_first(
    small, tmp_path, monkeypatch, readonly, shown
):
    path, _ = small
    real = os.access
    monkeypatch.setattr(
        os, "access", lambda p, mode: False if Path(p) == tmp_path else real(p, mode)
    )
    if readonly:
        stat = os.statvfs(tmp_path)
        fake = type("F", (), {"f_flag": stat.f_flag | os.ST_RDONLY})
        monkeypatch.setattr(os, "statvfs", lambda p: fake)
    result = CliRunner().invoke(app, ["run", str(path), "--out", str(tmp_path / "r")])
    assert result.exit_code == 2 and shown in result.stderr
    assert not (tmp_path / "r").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_a_folder_without_permission_is_refused(small, tmp_path):
    path, _ = small
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    proc, elapsed = edcbba("run", str(path), "--out", str(locked / "r"))
    assert_one_line_error(proc, elapsed, "EACCES", str(locked))


def test_a_full_disk_mid_batch_keeps_what_was_stored(small, tmp_path, monkeypatch):
    path, ref = small
    real = store_module.atomic_write_bytes
    writes = []

    def filling(target, data, sync_dir=False):
        writes.append(target)
        if target.parent.name == "parts" and len(writes) > 12:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(target))
        real(target, data, sync_dir)

    monkeypatch.setattr(store_module, "atomic_write_bytes", filling)
    out = tmp_path / "full"
    result = CliRunner().invoke(app, ["run", str(path), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 2
    assert "ENOSPC" in result.stderr and "run the same command again" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    kept = sorted(p.name for p in (out / "parts").iterdir())
    assert len([n for n in kept if n.startswith("chunk-")]) == 2 and len(kept) == 10

    monkeypatch.setattr(store_module, "atomic_write_bytes", real)
    result = CliRunner().invoke(app, ["run", str(path), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 0, result.output
    assert "quarantined" not in result.stderr
    assert_same(read(out), ref)


# Damaged parts -----------------------------------------------------------------------


def test_a_deleted_assignments_part_is_quarantined_and_run_again(small, tmp_path):
    path, ref = small
    out = tmp_path / "r"
    assert (
        edcbba("run", str(path), "--out", str(out), "--workers", "1", "--quiet")[0].returncode == 0
    )
    victim = sorted((out / "parts").glob("assignments-*.parquet"))[0]
    victim.unlink()
    proc, _ = edcbba("run", str(path), "--out", str(out), "--workers", "1", "--quiet")
    assert proc.returncode == 0, proc.stderr
    chunk = victim.stem.split("-")[1]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "quarantined 4" in lines[0] and f"runs-{chunk}.parquet" in lines[0]
    assert f"{victim.name} missing" in lines[0]
    assert sorted(p.name for p in (out / "quarantine").iterdir()) == sorted(
        [f"{t}-{chunk}.parquet" for t in ("runs", "worlds", "rounds")] + [f"chunk-{chunk}.json"]
    )
    assert_same(read(out), ref)


def test_a_truncated_part_is_quarantined_and_run_again(small, tmp_path):
    path, ref = small
    out = tmp_path / "r"
    assert (
        edcbba("run", str(path), "--out", str(out), "--workers", "1", "--quiet")[0].returncode == 0
    )
    victim = sorted((out / "parts").glob("rounds-*.parquet"))[-1]
    victim.write_bytes(victim.read_bytes()[:200])
    for _ in range(2):  # and every later resume works
        proc, _ = edcbba("run", str(path), "--out", str(out), "--workers", "1", "--quiet")
        assert proc.returncode == 0, proc.stderr
        assert_same(read(out), ref)
    assert (out / "quarantine" / victim.name).exists()


def test_report_on_a_truncated_table(small, tmp_path):
    path, _ = small
    out = tmp_path / "r"
    assert (
        edcbba("run", str(path), "--out", str(out), "--workers", "1", "--quiet")[0].returncode == 0
    )
    table = out / "runs.parquet"
    table.write_bytes(table.read_bytes()[:500])
    before = sorted(p.name for p in out.iterdir())
    proc, elapsed = edcbba("report", str(out))
    assert_one_line_error(proc, elapsed, str(table), "cannot be read")
    assert sorted(p.name for p in out.iterdir()) == before


# The scheduler -------------------------------------------------------------------------


def _closed_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.mark.parametrize(
    ("address", "fragment"),
    [
        ("xyz://foo", "give tcp://HOST:PORT"),
        ("tcp://localhost:99999", "'99999' is not a port number"),
        ("tcp://localhost:http", "is not a port number"),
        ("tcp://127.0.0.1:{closed}", "nothing answers at 127.0.0.1"),
    ],
)
def test_a_bad_or_dead_scheduler_fails_fast_and_creates_nothing(small, tmp_path, address, fragment):
    path, _ = small
    address = address.format(closed=_closed_port())
    out = tmp_path / "r"
    proc, elapsed = edcbba("run", str(path), "--out", str(out), "--scheduler", address)
    assert_one_line_error(proc, elapsed, f"--scheduler = {address!r}", fragment)
    assert not out.exists()


def test_a_scheduler_that_does_not_answer_in_time(monkeypatch):
    def silent(self, address):
        raise TimeoutError("timed out")

    monkeypatch.setattr(socket.socket, "connect", silent)
    with pytest.raises(OSError, match=r"no answer within 2.5 s"):
        experiment.probe_scheduler("tcp://192.0.2.1:8786")


# Exit codes ----------------------------------------------------------------------------


@pytest.mark.parametrize("failing", ["all", "some"])
def test_failed_runs_exit_1(small, tmp_path, monkeypatch, failing):
    path, _ = small
    real = experiment.run_one

    def broken(spec):
        if failing == "all" or spec.replicate == 1:
            raise RuntimeError("injected")
        return real(spec)

    monkeypatch.setattr(experiment, "run_one", broken)
    result = CliRunner().invoke(
        app, ["run", str(path), "--out", str(tmp_path / "r"), "--workers", "1"]
    )
    assert result.exit_code == 1
    assert ("(12 failed)" if failing == "all" else "(2 failed)") in result.output


# Signals -------------------------------------------------------------------------------


def _descendants(pid: int) -> list[int]:
    found = []
    for tasks in glob.glob(f"/proc/{pid}/task/*/children"):
        try:
            children = Path(tasks).read_text().split()
        except OSError:
            continue
        for child in map(int, children):
            found += [child, *_descendants(child)]
    return found


def _running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.fixture(scope="module")
def longer(tmp_path_factory):
    root = tmp_path_factory.mktemp("signals")
    path = root / "longer.yaml"
    path.write_text(SMALL.format(replicates=60))
    proc, _ = edcbba("run", str(path), "--out", str(root / "whole"), "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    return path, read(root / "whole")


def _interrupt(path: Path, out: Path, send, *backend: str) -> tuple[int, str, list[int]]:
    """Start a batch, signal it once its first chunk is stored; exit code, stderr, workers."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "edcbba", "run", str(path), "--out", str(out), "--quiet", *backend],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while not glob.glob(str(out / "parts" / "chunk-*.json")) and time.monotonic() < deadline:
        time.sleep(0.02)
    workers = _descendants(proc.pid)
    send(proc)
    _, stderr = proc.communicate(timeout=60)
    deadline = time.monotonic() + 15  # generous: a loaded machine reaps slowly
    while any(_running(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    return proc.returncode, stderr, [pid for pid in workers if _running(pid)]


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs /proc")
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_stop_workers_and_resume(longer, tmp_path, signum):
    path, whole = longer
    out = tmp_path / "r"
    code, stderr, left = _interrupt(path, out, lambda p: p.send_signal(signum), "--workers", "2")
    assert code == 130 and stderr.strip() == INTERRUPTED
    assert left == []
    stored = len(pd.read_parquet(out / "runs.parquet"))
    assert 0 < stored < 120
    proc, _ = edcbba("run", str(path), "--out", str(out), "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert f"resuming: {stored} of 120" in proc.stdout and proc.stderr == ""
    assert_same(read(out), whole)


def _ctrl_c_twice(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGINT)
    time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs /proc")
@pytest.mark.parametrize(
    "backend",
    [("--workers", "2"), ("--workers", "2", "--scheduler", "local")],
    ids=["procs", "dask"],
)
def test_ctrl_c_twice_ends_quietly(longer, tmp_path, backend):
    path, whole = longer
    out = tmp_path / "r"
    code, stderr, left = _interrupt(path, out, _ctrl_c_twice, *backend)
    assert code == 130 and stderr.strip() == INTERRUPTED
    assert left == []
    proc, _ = edcbba("run", str(path), "--out", str(out), "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert_same(read(out), whole)
