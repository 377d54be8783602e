"""``edcbba trace``: one traced run of a results folder as a pcap file."""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd
import typer

from edcbba.experiment import expand
from edcbba.pcap import run_packets, write_pcap
from edcbba.scenario import ScenarioError, load_scenario
from edcbba_cli.output import console, fail
from edcbba_cli.preflight import describe


def trace(
    folder: Path = typer.Argument(..., help="results folder of a batch run with --trace"),
    run: str = typer.Option(..., "--run", help="the run's run_id (runs.parquet)"),
    pcap: Path = typer.Option(..., "--pcap", help="pcap file to write"),
) -> None:
    """Write one run's frames as a pcap file (802.11 frames, one per frame as sent).

    The run is simulated again from the folder's scenario.yaml (runs are
    deterministic) to recover each frame's encoded bytes; its frame count is checked
    against frames.parquet. Exit code 2 on bad input.
    """
    stored = _stored_frames(folder, run)
    try:
        sc, _ = load_scenario(folder / "scenario.yaml")
        specs = {spec.run_id: spec for spec in expand(sc)}
    except ScenarioError as exc:
        fail(str(exc))
    if run not in specs:
        fail(f"--run = {run!r}: not a run of {folder / 'scenario.yaml'} (was it changed?)")
    _check_writable(pcap)
    packets = run_packets(specs[run])
    if len(packets) != stored:
        fail(f"run {run}: simulated again it sent {len(packets)} frames, not {stored}")
    try:
        write_pcap(pcap, packets)
    except OSError as exc:
        fail(f"--pcap = {str(pcap)!r}: cannot write there: {describe(exc)}")
    console.print(f"{len(packets)} frames of run {run} -> {pcap}")


def _stored_frames(folder: Path, run: str) -> int:
    """The number of frames of ``run`` in the folder's frames.parquet (exit 2 if none)."""
    if not (folder / "scenario.yaml").is_file():
        fail(f"{folder}: no scenario.yaml there: not a results folder")
    path = folder / "frames.parquet"
    if not path.is_file():
        fail(f"{folder}: no frames.parquet there: run the batch with --trace")
    try:
        frames = pd.read_parquet(path, columns=["run_id", "frame"])
    except Exception as exc:  # noqa: BLE001 - any reader error means a damaged file
        fail(f"{path}: unreadable ({type(exc).__name__})")
    mine = frames.loc[frames["run_id"] == run, "frame"]
    if mine.empty:
        ids = frames["run_id"].nunique()
        fail(f"--run = {run!r}: no such run in {path} ({ids} traced run(s) there)")
    return int(mine.nunique())


def _check_writable(path: Path) -> None:
    """Exit 2 before simulating if ``path`` cannot be written."""
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        fail(f"--pcap = {str(path)!r}: is a folder")
    if not parent.is_dir():
        fail(f"--pcap = {str(path)!r}: no folder {str(parent)!r}")
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        fail(f"--pcap = {str(path)!r}: not writable")
