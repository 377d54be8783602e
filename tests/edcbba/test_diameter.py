"""The runs' hop diameter (scipy's breadth-first search) is networkx's."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from edcbba.measure import _diameter


@pytest.mark.parametrize("seed", range(5))
def test_the_diameter_is_networkx_s(seed):
    rng = np.random.default_rng(seed)
    for n, radius in ((1, 0.3), (30, 0.35), (60, 0.2), (40, 0.12)):
        graph = nx.random_geometric_graph(n, radius, seed=int(rng.integers(1 << 30)))
        want = int(nx.diameter(graph)) if nx.is_connected(graph) else None
        assert _diameter(graph) == want
    assert _diameter(nx.Graph()) is None
