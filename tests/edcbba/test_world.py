"""Placement: the chained layout is connected within the link range."""

from __future__ import annotations

import networkx as nx
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from edcbba.world import chained_positions


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), count=st.integers(2, 50))
def test_chained_layout_is_connected_inside_the_area(seed, count):
    points = chained_positions(count, (100.0, 100.0), 10.0, np.random.default_rng(seed))
    assert np.all((points >= 0) & (points <= 100))
    d = np.linalg.norm(points[:, None] - points[None], axis=-1)
    graph = nx.from_numpy_array((d <= 10.0) & ~np.eye(count, dtype=bool))
    assert nx.is_connected(graph)
