"""The compiled receptions against their numpy code, frame by frame.

`netsim.reception_kernel` runs `ChunkedSinrReception`'s frame starts and ends for the
Wi-Fi channels, and `UnitDiskReception`'s; their ``reference`` flags run the
numpy code instead. Every frame's outcome at every node, and every counter, must be
the same either way.
"""

import numpy as np
import pytest

from netsim.mobility import RandomWaypoint
from netsim.reception import UnitDiskReception
from netsim.reception_chunks import ChunkedSinrReception
from netsim.reception_kernel import SLOTS_AT
from tests.netsim.conftest import frame_trace

WIFI = {"preset": "wifi-6mbps"}
#: Capture by 6 dB, receivers locking at once (no preamble detection).
CAPTURE_AT_ONCE = {**WIFI, "phy": {"capture_margin_db": 6.0, "preamble_detection_dbm": None}}

CASES = [
    (WIFI, 30, False, "saturated"),
    (WIFI, 60, True, "saturated"),
    (WIFI, 40, False, "rounds"),  # every node at once: windows that overlap, slot growth
    (WIFI, 80, True, "poisson"),
    ({**WIFI, "phy": {"preamble_detection_dbm": None}}, 30, False, "saturated"),
    ({**WIFI, "phy": {"preamble_detection_dbm": None}}, 60, True, "rounds"),
    ({**WIFI, "bitrate_bps": 24e6, "phy": {"mode": "ofdm-24mbps"}}, 40, True, "rounds"),
    ({**WIFI, "half_duplex": False}, 30, False, "saturated"),
    ({**WIFI, "queue": "fifo", "max_frame_bytes": 60}, 30, True, "rounds"),
    ({**WIFI, "phy": {"capture_margin_db": 3.0}}, 30, False, "saturated"),
    ({**WIFI, "phy": {"capture_margin_db": 3.0}}, 60, True, "rounds"),
    (CAPTURE_AT_ONCE, 40, True, "rounds"),
    ({**WIFI, "phy": {"fading": "rayleigh"}}, 40, True, "saturated"),
    ({**WIFI, "phy": {"fading": "nakagami", "capture_margin_db": 3.0}}, 40, False, "rounds"),
]


def _run(mapping, n, spread, traffic, seed, sim_s=None, mobility=None):
    media = []
    if sim_s is None:
        sim_s = 0.4 if mapping.get("preset") == "802.15.4" else 0.04  # 250 kb/s: long frames
    trace, counts = frame_trace(
        mapping, n, spread, traffic, sim_s, seed, medium_out=media, mobility=mobility
    )
    return trace, counts, media[0]._reception


@pytest.mark.parametrize(("mapping", "n", "spread", "traffic"), CASES)
def test_compiled_frames_have_every_outcome_of_the_numpy_code(
    monkeypatch, mapping, n, spread, traffic
):
    compiled, counts, reception = _run(mapping, n, spread, traffic, seed=n)
    assert reception._state is not None
    monkeypatch.setattr(ChunkedSinrReception, "reference", True)
    reference, reference_counts, reference_reception = _run(mapping, n, spread, traffic, seed=n)
    assert reference_reception._state is None
    assert counts == reference_counts
    assert counts["frames"] > 20
    assert counts["drops_collision"] > 0  # contention, not frames one by one
    assert counts["drops_sinr"] + counts["drops_half_duplex"] > 0
    for column, values in reference.items():
        np.testing.assert_array_equal(compiled[column], values, err_msg=column)


def test_slots_grow_past_the_first_capacity_when_many_frames_are_on_the_air(monkeypatch):
    compiled, counts, reception = _run(WIFI, 120, True, "rounds", seed=1)
    assert reception._state[SLOTS_AT].shape[0] >= 32  # more than 16 frames on the air at once
    monkeypatch.setattr(ChunkedSinrReception, "reference", True)
    reference, reference_counts, _ = _run(WIFI, 120, True, "rounds", seed=1)
    assert counts == reference_counts
    for column, values in reference.items():
        np.testing.assert_array_equal(compiled[column], values, err_msg=column)


def _walkers(positions):
    """Nodes at 20-40 m/s over a square as wide as the layout: links come and go."""
    side = float(positions.max())
    rngs = np.random.default_rng(9).spawn(len(positions))
    return RandomWaypoint(positions, (side, side), 20.0, 40.0, 0.0, rngs)


@pytest.mark.parametrize("reception", ["sinr", "unit_disk"])
def test_compiled_frames_follow_moving_nodes_as_the_numpy_code_does(monkeypatch, reception):
    mapping = {**WIFI, "reception": reception}
    compiled, counts, _ = _run(mapping, 40, True, "poisson", 3, sim_s=0.5, mobility=_walkers)
    monkeypatch.setattr(ChunkedSinrReception, "reference", True)
    monkeypatch.setattr(UnitDiskReception, "reference", True)
    reference, reference_counts, _ = _run(
        mapping, 40, True, "poisson", 3, sim_s=0.5, mobility=_walkers
    )
    assert counts == reference_counts
    assert counts["topology_changes"] > 10
    for column, values in reference.items():
        np.testing.assert_array_equal(compiled[column], values, err_msg=column)


@pytest.mark.parametrize(
    "mapping",
    [
        {**WIFI, "phy": {"error_model": "nist"}},
        {**WIFI, "phy": {"arrival_order": "distance", "preamble_detection_dbm": None}},
        {"preset": "802.15.4"},
    ],
)
def test_configurations_the_kernel_does_not_cover_run_the_numpy_code(mapping):
    _, counts, reception = _run(mapping, 20, False, "rounds", seed=2)
    assert reception._state is None
    assert counts["frames"] > 0


JITTER_UNIT_DISK = {
    "reception": "unit_disk",
    "mac": {"kind": "jitter", "jitter_s": 0.001},
    "range_m": 20.0,
    "bitrate_bps": 1e6,
}
UNIT_DISK = [
    ({**WIFI, "reception": "unit_disk"}, 30, False, "saturated"),
    ({**WIFI, "reception": "unit_disk"}, 60, True, "saturated"),
    ({**WIFI, "reception": "unit_disk"}, 60, True, "rounds"),
    ({**WIFI, "reception": "unit_disk", "half_duplex": False}, 30, False, "rounds"),
    ({"preset": "802.15.4", "reception": "unit_disk"}, 20, False, "rounds"),  # turnaround
    (JITTER_UNIT_DISK, 40, True, "rounds"),
]


@pytest.mark.parametrize(("mapping", "n", "spread", "traffic"), UNIT_DISK)
def test_compiled_unit_disk_frames_have_every_outcome_of_the_numpy_code(
    monkeypatch, mapping, n, spread, traffic
):
    compiled, counts, reception = _run(mapping, n, spread, traffic, seed=n)
    assert isinstance(reception, UnitDiskReception)
    monkeypatch.setattr(UnitDiskReception, "reference", True)
    reference, reference_counts, _ = _run(mapping, n, spread, traffic, seed=n)
    assert counts == reference_counts
    assert counts["frames"] > 20
    assert counts["drops_collision"] > 0
    for column, values in reference.items():
        np.testing.assert_array_equal(compiled[column], values, err_msg=column)
