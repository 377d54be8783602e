"""The DCF's backoff timers: one SimPy event for the earliest, the order of one per timer.

`netsim.mac.Dcf` keeps its backoff timers itself and queues only the earliest in
SimPy. ``Dcf.reference`` queues every timer when it is set, as one SimPy timeout per
timer did; every frame's outcome at every node must be the same either way.
"""

import numpy as np
import pytest

from netsim.mac import Dcf
from tests.netsim.conftest import frame_trace as _trace

WIFI = {"preset": "wifi-6mbps"}


CASES = [
    (WIFI, 30, False, "saturated"),
    (WIFI, 60, True, "saturated"),
    ({**WIFI, "reception": "unit_disk"}, 40, False, "rounds"),
    ({**WIFI, "reception": "unit_disk"}, 60, True, "poisson"),
    ({**WIFI, "mac": {"post_backoff": True}}, 30, False, "rounds"),
    ({**WIFI, "mac": {"post_backoff": True, "sense_delay_s": 4e-6}}, 40, True, "saturated"),
    ({**WIFI, "mac": {"access_jitter_s": 2e-4}}, 30, False, "rounds"),
    ({**WIFI, "queue": "fifo", "max_frame_bytes": 60}, 30, False, "rounds"),
]


@pytest.mark.parametrize(("mapping", "n", "spread", "traffic"), CASES)
def test_queued_timers_give_every_frame_the_outcome_of_one_timeout_per_timer(
    monkeypatch, mapping, n, spread, traffic
):
    queued, counts = _trace(mapping, n, spread, traffic, 0.03, seed=n)
    monkeypatch.setattr(Dcf, "reference", True)
    reference, reference_counts = _trace(mapping, n, spread, traffic, 0.03, seed=n)
    assert counts == reference_counts
    assert counts["frames"] > 20
    assert counts["drops_collision"] > 0  # contention, not frames one by one
    for column, values in reference.items():
        np.testing.assert_array_equal(queued[column], values, err_msg=column)
