"""The report a results folder gets: the paper's evaluation or a protocol comparison.

A folder of CBBA and ED-CBBA runs on a lossless channel is the paper's setting and gets
:func:`analysis.paper.write_report`; any other (more protocols, loss) gets
:func:`analysis.study.write_study_report`.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from analysis.missions import is_mission, write_mission_report
from analysis.paper import write_report
from analysis.study import write_study_report

#: The protocols of the paper's evaluation.
PAPER_PROTOCOLS = frozenset({"cbba", "ed-cbba"})


def is_paper_setting(runs: pd.DataFrame) -> bool:
    """Whether the runs are the paper's setting: only CBBA and ED-CBBA, no loss.

    Args:
        runs: the ``runs`` table, at least its ``protocol`` and ``loss_p`` columns.
    """
    return set(runs["protocol"]) <= PAPER_PROTOCOLS and bool((runs["loss_p"] == 0).all())


def write_report_for(folder: str | Path, out: str | Path | None = None) -> Path:
    """Figures and REPORT.md for a results folder, whichever report its runs call for.

    Args:
        folder: a results folder written by ``edcbba run``.
        out: where to write [default: ``folder``].

    Returns:
        The path of the REPORT.md written.

    Raises:
        FileNotFoundError: if the folder has no ``runs.parquet``.
        ValueError: if the runs cannot give the report (e.g. no paired worlds).
    """
    runs_path = Path(folder) / "runs.parquet"
    if not runs_path.exists():
        raise FileNotFoundError(f"{folder}: no runs.parquet (is this a results folder?)")
    runs = pd.read_parquet(runs_path)
    if is_mission(runs):
        return write_mission_report(folder, out)
    if is_paper_setting(runs):
        return write_report(folder, out)
    return write_study_report(folder, out)
