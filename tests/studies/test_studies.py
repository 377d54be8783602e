"""The validation studies run from their new home, one small instance each."""

from __future__ import annotations

import subprocess
import sys

import pytest

from studies import channel_load, validate_backbone


@pytest.mark.parametrize("mac", ["none", "jitter", "csma"])
def test_channel_load_gives_a_delivery_ratio(mac):
    ratio = channel_load.delivery_ratio(mac, 0.2, nodes=4, seconds=0.2, seed=7)
    assert 0.0 < ratio <= 1.0


def test_validate_backbone_checks_one_ideal_world():
    row = validate_backbone.ideal_instance((2, 5, 8, 0))
    assert row["k"] == 2
    assert row["ok"] and row["bound"] and row["ed_same"]


@pytest.mark.parametrize("module", ["studies.channel_load", "studies.validate_backbone"])
def test_python_m_studies(module):
    proc = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert f"python -m {module}" in " ".join(proc.stdout.split())
