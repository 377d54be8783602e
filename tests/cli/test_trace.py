"""``edcbba run --trace`` and ``edcbba trace``: frames.parquet, resumes, the pcap file."""

from __future__ import annotations

import json
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from edcbba.messages import KIND_DIGEST, KIND_FULL, decode_state
from edcbba.pcap import ETHERTYPE, LINKTYPE_IEEE802_11, PCAP_MAGIC
from edcbba.schema import table_columns

TRACED = """
name: traced
seed: 4
replicates: 2
world:
  agents: {count: 5, placement: chained, link_range_m: 10}
  tasks: {count: 6}
algorithm: {protocol: ed-cbba, bundle_size: 2}
channel: {range_m: 10, header_bytes: 20, max_frame_bytes: 80, loss: {model: bernoulli, p: 0.2}}
sweep:
  algorithm.protocol: [cbba, ed-cbba-digest]
"""
TABLES = ("runs", "assignments", "worlds", "rounds")


def edcbba(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "edcbba", *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("trace")
    scenario = root / "traced.yaml"
    scenario.write_text(TRACED)
    plain = edcbba("run", str(scenario), "--out", str(root / "plain"), "--workers", "1")
    traced = edcbba(
        "run", str(scenario), "--out", str(root / "traced"), "--workers", "2", "--trace"
    )
    assert plain.returncode == 0, plain.stderr
    assert traced.returncode == 0, traced.stderr
    return root, scenario


def _table(folder: Path, name: str) -> pd.DataFrame:
    return pd.read_parquet(folder / f"{name}.parquet").drop(
        columns=["wall_time_s"], errors="ignore"
    )


def test_results_rows_are_identical_with_and_without_trace(folders):
    root, _ = folders
    for name in TABLES:
        pd.testing.assert_frame_equal(_table(root / "plain", name), _table(root / "traced", name))
    assert not (root / "plain" / "frames.parquet").exists()
    assert not list((root / "plain" / "parts").glob("frames-*"))


def test_frames_parquet_matches_the_counters(folders):
    root, _ = folders
    frames = pd.read_parquet(root / "traced" / "frames.parquet")
    runs = pd.read_parquet(root / "traced" / "runs.parquet")
    assert list(frames.columns) == table_columns("frames")
    assert list(frames["run_id"].unique()) == list(runs["run_id"])
    for run in runs.itertuples():
        mine = frames[frames["run_id"] == run.run_id]
        assert mine["frame"].nunique() == run.frames_total > run.transmissions  # fragments
        assert mine["message"].nunique() == run.transmissions
        first = mine.drop_duplicates("frame")
        # Default level: every message went on the air, each frame with its 20-byte header.
        assert first["bytes"].sum() == run.bytes_sent_total + 20 * run.frames_total
        assert first["bytes"].sum() == run.frame_bytes_total
        # A (message, receiver) pair is delivered iff every fragment is; else its
        # first dropped fragment's reason is the counted one.
        pairs = mine.groupby(["message", "receiver"])["outcome"].agg(
            lambda o: next((x for x in o if x != "delivered"), "delivered")
        )
        counts = pairs.value_counts()
        assert counts.get("delivered", 0) == run.receptions
        assert counts.get("loss", 0) == run.drops_loss
        assert counts.get("range", 0) == run.drops_range
    manifest = json.loads((root / "traced" / "manifest.json").read_text())
    assert manifest["traced"] is True


def test_chunk_manifests_list_the_frames_parts(folders):
    root, _ = folders
    frames = pd.read_parquet(root / "traced" / "frames.parquet")
    per_run = frames["run_id"].value_counts()
    for path in (root / "traced" / "parts").glob("chunk-*.json"):
        manifest = json.loads(path.read_text())
        assert "frames" in manifest["parts"]
        for rid, entry in manifest["runs"].items():
            assert entry["frames"] == per_run[rid]


def test_resume_traced_and_untraced(folders, tmp_path):
    root, scenario = folders
    out = tmp_path / "resumed"
    shutil.copytree(root / "plain", out)
    # Untraced runs are run again when the batch is traced...
    traced = edcbba("run", str(scenario), "--out", str(out), "--workers", "1", "--trace")
    assert traced.returncode == 0, traced.stderr
    assert "resuming" not in traced.stdout
    pd.testing.assert_frame_equal(
        pd.read_parquet(out / "frames.parquet"),
        pd.read_parquet(root / "traced" / "frames.parquet"),
    )
    for name in TABLES:
        pd.testing.assert_frame_equal(_table(out, name), _table(root / "plain", name))
    # ...traced ones resume...
    again = edcbba("run", str(scenario), "--out", str(out), "--workers", "1", "--trace")
    assert again.returncode == 0 and "resuming: 4 of 4" in again.stdout
    # ...and an untraced batch leaves no frames.parquet behind.
    plain = edcbba("run", str(scenario), "--out", str(out), "--workers", "1")
    assert plain.returncode == 0 and "resuming: 4 of 4" in plain.stdout
    assert not (out / "frames.parquet").exists()


def _read_pcap(path: Path) -> tuple[tuple, list[tuple[int, int, bytes]]]:
    data = path.read_bytes()
    header = struct.unpack_from("<IHHiIII", data)
    records, offset = [], 24
    while offset < len(data):
        seconds, micros, captured, original = struct.unpack_from("<IIII", data, offset)
        assert captured == original
        offset += 16
        records.append((seconds, micros, data[offset : offset + captured]))
        offset += captured
    assert offset == len(data)
    return header, records


@pytest.fixture(scope="module")
def pcap(folders):
    root, _ = folders
    runs = pd.read_parquet(root / "traced" / "runs.parquet")
    run_id = runs.loc[runs["protocol"] == "ed-cbba-digest", "run_id"].iloc[0]
    path = root / "run.pcap"
    proc = edcbba("trace", str(root / "traced"), "--run", run_id, "--pcap", str(path))
    assert proc.returncode == 0, proc.stderr
    frames = pd.read_parquet(root / "traced" / "frames.parquet")
    return path, frames[frames["run_id"] == run_id].drop_duplicates("frame")


def test_pcap_holds_one_record_per_frame(pcap):
    path, frames = pcap
    header, records = _read_pcap(path)
    assert header[:3] == (PCAP_MAGIC, 2, 4) and header[6] == LINKTYPE_IEEE802_11
    assert len(records) == len(frames)
    kinds = set()
    for (seconds, micros, data), frame in zip(records, frames.itertuples(), strict=True):
        assert seconds * 1_000_000 + micros == round(frame.t_start_s * 1_000_000)
        # 802.11 header + LLC/SNAP + the frame's payload bytes (header_bytes = 20).
        assert len(data) == 24 + 8 + frame.bytes - 20
        assert data[0] == 0x08 and data[4:10] == b"\xff" * 6
        assert int.from_bytes(data[14:16], "big") == frame.sender
        assert int.from_bytes(data[30:32], "big") == ETHERTYPE
        sequence = int.from_bytes(data[22:24], "little")
        assert sequence >> 4 == frame.frame % 4096
        if sequence & 0xF == 0:  # a message's first fragment starts with its kind
            kind = data[32]
            assert kind == (KIND_FULL if frame.kind == "full" else KIND_DIGEST)
            kinds.add(frame.kind)
    assert kinds == {"full", "digest"}


def test_pcap_fragments_reassemble_to_full_messages(pcap):
    path, frames = pcap
    _, records = _read_pcap(path)
    messages: dict[int, bytes] = {}
    for (_, _, data), frame in zip(records, frames.itertuples(), strict=True):
        messages[frame.message] = messages.get(frame.message, b"") + data[32:]
    kinds = dict(zip(frames["message"], frames["kind"], strict=False))
    full = [m for m, k in kinds.items() if k == "full"]
    for message in full:
        sender, bids, winners, stamps = decode_state(messages[message])
        assert bids.size == 6 and winners.size == 6 and stamps.size == 5
        assert sender == frames.loc[frames["message"] == message, "sender"].iloc[0]


@pytest.mark.skipif(shutil.which("tshark") is None, reason="tshark is not installed")
def test_tshark_reads_every_packet(pcap):
    path, frames = pcap
    proc = subprocess.run(["tshark", "-r", str(path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert len(proc.stdout.splitlines()) == len(frames)


@pytest.mark.parametrize(
    ("where", "run", "pcap_path", "fragment"),
    [
        ("traced", "0123456789abcdef", "ok.pcap", "no such run"),
        ("plain", None, "ok.pcap", "no frames.parquet"),
        ("empty", "0123456789abcdef", "ok.pcap", "no scenario.yaml"),
        ("traced", None, "missing/ok.pcap", "no folder"),
        ("traced", None, ".", "is a folder"),
    ],
)
def test_trace_bad_input_exits_2_with_one_line(folders, tmp_path, where, run, pcap_path, fragment):
    root, _ = folders
    (root / "empty").mkdir(exist_ok=True)
    if run is None:
        run = pd.read_parquet(root / "traced" / "runs.parquet")["run_id"].iloc[0]
    target = tmp_path / pcap_path
    proc = edcbba("trace", str(root / where), "--run", run, "--pcap", str(target))
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and fragment in proc.stderr, proc.stderr
