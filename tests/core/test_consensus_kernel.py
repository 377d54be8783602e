"""The compiled Table 1 loop decides and merges exactly as the numpy batch does.

Random team views built to reach every kind of row (sender, receiver, nobody, the same
or two different other agents; equal bids broken by index; equal, newer and older
timestamps) are merged both ways and must be bit for bit equal.
"""

from __future__ import annotations

import numpy as np
import pytest

from edcbba.core.consensus import apply_messages_batch
from edcbba.core.consensus_kernel import apply_messages_loop
from edcbba.core.state import NO_WINNER


def _views(rng, n_agents, n_tasks):
    winners = rng.integers(-1, n_agents, size=(n_agents, n_tasks))
    # Few distinct bid and stamp values, so that ties and equal stamps are common.
    bids = rng.choice([0.0, 10.0, 20.0, 30.0], size=(n_agents, n_tasks))
    bids[winners == NO_WINNER] = 0.0
    stamps = rng.choice([0.0, 1.0, 2.0, 3.0], size=(n_agents, n_agents))
    return bids, winners, stamps


@pytest.mark.parametrize("seed", range(12))
def test_the_loop_and_the_batch_agree_on_random_views(seed):
    rng = np.random.default_rng(seed)
    n_agents, n_tasks = 9, 40
    bids, winners, stamps = _views(rng, n_agents, n_tasks)
    snap_bids, snap_winners, snap_stamps = _views(rng, n_agents, n_tasks)
    receivers = rng.permutation(n_agents)[:6]
    senders = np.array([(r + 1 + rng.integers(n_agents - 1)) % n_agents for r in receivers])
    received = rng.choice([2.0, 3.0, 4.0], size=receivers.size)
    # A few messages carry exactly the receiver's view: the loop only merges stamps.
    for b in (0, 3):
        snap_bids[senders[b]] = bids[receivers[b]]
        snap_winners[senders[b]] = winners[receivers[b]]
    same = np.all(snap_bids[senders] == bids[receivers], axis=1) & np.all(
        snap_winners[senders] == winners[receivers], axis=1
    )
    assert same.any()

    a = [x.copy() for x in (bids, winners, stamps)]
    touched_batch = apply_messages_batch(
        *a, receivers, senders, snap_bids[senders], snap_winners[senders], snap_stamps[senders],
        received,
    )  # fmt: skip
    b = [x.copy() for x in (bids, winners, stamps)]
    touched_loop = apply_messages_loop(
        *b, receivers, senders, snap_bids, snap_winners, snap_stamps, received, same
    )
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert sorted(touched_batch.tolist()) == sorted(touched_loop.tolist())
    assert touched_loop.size > 0  # the table did act
