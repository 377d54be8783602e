"""Which report a results folder gets: the paper's for CBBA and ED-CBBA without loss."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from analysis import report


def runs(protocols: list[str], loss: list[float]) -> pd.DataFrame:
    return pd.DataFrame({"protocol": protocols, "loss_p": loss, "rounds": range(len(loss))})


@pytest.mark.parametrize(
    ("protocols", "loss", "paper"),
    [
        (["cbba", "ed-cbba"], [0.0, 0.0], True),
        (["ed-cbba", "ed-cbba"], [0.0, 0.0], True),
        (["cbba", "ed-cbba"], [0.0, 0.1], False),
        (["cbba", "ed-cbba-digest"], [0.0, 0.0], False),
        (["cbba", "acbba"], [0.3, 0.3], False),
    ],
)
def test_paper_setting_is_cbba_and_ed_cbba_without_loss(protocols, loss, paper):
    assert report.is_paper_setting(runs(protocols, loss)) is paper


@pytest.mark.parametrize(
    ("protocols", "loss", "chosen"),
    [
        (["cbba", "ed-cbba"], [0.0, 0.0], "paper"),
        (["cbba", "ed-cbba"], [0.2, 0.2], "study"),
        (["cbba", "ed-cbba", "ed-cbba-digest"], [0.0, 0.0, 0.0], "study"),
    ],
)
def test_write_report_for_picks_by_the_runs(tmp_path, monkeypatch, protocols, loss, chosen):
    runs(protocols, loss).to_parquet(tmp_path / "runs.parquet")
    calls = []

    def writer(name):
        def write(folder, out=None):
            calls.append((name, Path(folder), out))
            return Path(out or folder) / "REPORT.md"

        return write

    monkeypatch.setattr(report, "write_report", writer("paper"))
    monkeypatch.setattr(report, "write_study_report", writer("study"))
    path = report.write_report_for(tmp_path, tmp_path / "out")
    assert calls == [(chosen, tmp_path, tmp_path / "out")]
    assert path == tmp_path / "out" / "REPORT.md"


def test_write_report_for_needs_a_results_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="runs.parquet"):
        report.write_report_for(tmp_path)
