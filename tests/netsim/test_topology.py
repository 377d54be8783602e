import math
import os
import subprocess
import sys

import numpy as np
import pytest
import simpy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from netsim import ChannelConfig, Medium

coordinate = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False, allow_infinity=False)
# Rounded coordinates make exact-boundary pairs (distance == range) likely.
grid_coordinate = st.integers(min_value=-10, max_value=10).map(float)


def brute_force_neighbours(positions, range_m):
    n = len(positions)
    result = []
    for a in range(n):
        row = []
        for b in range(n):
            if a == b:
                continue
            dx = positions[a][0] - positions[b][0]
            dy = positions[a][1] - positions[b][1]
            if math.sqrt(dx * dx + dy * dy) <= range_m:
                row.append(b)
        result.append(row)
    return result


# make_medium is a pure factory, so sharing it across examples is safe.
@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    positions=st.lists(st.tuples(coordinate, coordinate), min_size=1, max_size=25)
    | st.lists(st.tuples(grid_coordinate, grid_coordinate), min_size=1, max_size=25),
    range_m=st.floats(min_value=0.5, max_value=60.0) | st.sampled_from([1.0, 5.0, 10.0]),
)
def test_in_range_iff_distance_at_most_range(make_medium, positions, range_m):
    _, medium = make_medium(positions, range_m=range_m)
    expected = brute_force_neighbours(positions, range_m)
    for a in range(len(positions)):
        got = medium.neighbours(a)
        assert got.tolist() == expected[a]
        assert np.all(np.diff(got) > 0)
    graph = medium.graph()
    assert sorted(graph.nodes) == list(range(len(positions)))
    expected_edges = {(a, b) for a in range(len(positions)) for b in expected[a] if a < b}
    assert {tuple(sorted(e)) for e in graph.edges} == expected_edges


def test_boundary_distance_is_in_range(make_medium):
    _, medium = make_medium([[0.0, 0.0], [3.0, 4.0], [3.0, 4.0 + 1e-9]], range_m=5.0)
    assert medium.neighbours(0).tolist() == [1]


def test_neighbours_are_read_only(make_medium):
    _, medium = make_medium([[0.0, 0.0], [1.0, 0.0]])
    with pytest.raises(ValueError):
        medium.neighbours(0)[0] = 5


def test_graph_attributes_are_python_scalars(make_medium):
    _, medium = make_medium([[0.0, 0.0], [3.0, 4.0]])
    graph = medium.graph()
    assert graph.edges[0, 1]["distance_m"] == 5.0
    assert type(graph.edges[0, 1]["distance_m"]) is float
    assert graph.nodes[1]["pos"] == (3.0, 4.0)


@pytest.mark.parametrize("shape", [(3,), (3, 3), (0, 2)])
def test_bad_positions_shape_rejected(make_medium, shape):
    with pytest.raises(ValueError, match="positions_m"):
        make_medium(np.zeros(shape))


def test_non_finite_positions_rejected(make_medium):
    with pytest.raises(ValueError, match="finite"):
        make_medium([[0.0, 0.0], [math.nan, 1.0]])


def test_rng_must_be_generator():
    with pytest.raises(TypeError, match="rng"):
        Medium(simpy.Environment(), ChannelConfig(), np.zeros((2, 2)), 42)


def test_radio_is_cached_and_node_checked(make_medium):
    _, medium = make_medium([[0.0, 0.0], [1.0, 0.0]])
    assert medium.radio(1) is medium.radio(1)
    assert medium.radio(np.int64(0)).node == 0
    with pytest.raises(ValueError, match="node=2"):
        medium.radio(2)


def test_netsim_imports_no_algorithm_or_schema_packages():
    code = (
        "import sys, netsim; "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('edcbba', 'pydantic')]; "
        "assert not bad, bad"
    )
    # The child sees the parent's sys.path, so it imports this very netsim.
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
