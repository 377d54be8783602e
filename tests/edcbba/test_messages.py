"""The wire format: sizes are measured from the encoding."""

from __future__ import annotations

import numpy as np

from edcbba.messages import decode_state, encode_state, state_message_bytes


def test_round_trip_and_size():
    rng = np.random.default_rng(3)
    bids = rng.uniform(0, 100, 20)
    winners = rng.integers(-1, 10, 20)
    stamps = rng.uniform(0, 50, 10)
    data = encode_state(7, bids, winners, stamps)
    sender, b, w, s = decode_state(data)
    assert sender == 7
    np.testing.assert_array_equal(b, bids)
    np.testing.assert_array_equal(w, winners)
    np.testing.assert_array_equal(s, stamps)
    # 7-byte header, 8 + 2 bytes per task, 8 per agent.
    assert len(data) == state_message_bytes(20, 10) == 7 + 10 * 20 + 8 * 10


def test_size_grows_with_tasks_and_agents():
    assert state_message_bytes(40, 10) - state_message_bytes(20, 10) == 200
    assert state_message_bytes(20, 20) - state_message_bytes(20, 10) == 80
