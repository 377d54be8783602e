"""``edcbba.batch``: what is left of a batch, and running it chunk by chunk into a store."""

from __future__ import annotations

import pytest

from edcbba.batch import StoreWriteFailed, open_batch, run_batch
from edcbba.experiment import InProcessExecutor, expand
from edcbba.scenario import parse_scenario
from edcbba.store import ResultsStore

TEXT = """
name: tiny
seed: 2
replicates: 2
world:
  agents: {count: 4, placement: chained}
  tasks: {count: 5}
algorithm: {protocol: cbba, bundle_size: 2}
channel: {range_m: 10}
sweep:
  algorithm.protocol: [cbba, ed-cbba]
"""


def test_run_batch_stores_every_chunk_and_a_resume_has_nothing_left(tmp_path):
    scenario = parse_scenario(TEXT)
    specs = expand(scenario)
    store = ResultsStore(tmp_path / "out", scenario, TEXT)
    pending = open_batch(store, specs)
    assert pending.stored == 0 and pending.todo == specs
    seen = []
    assert run_batch(pending.todo, store, InProcessExecutor(), on_chunk=seen.append) == 0
    assert sorted(r.run["run_id"] for chunk in seen for r in chunk) == sorted(
        s.run_id for s in specs
    )
    again = open_batch(ResultsStore(tmp_path / "out", scenario, TEXT), specs)
    assert again.stored == len(specs) and again.todo == []


def test_a_failed_write_raises_with_the_os_error(tmp_path, monkeypatch):
    scenario = parse_scenario(TEXT)
    specs = expand(scenario)
    store = ResultsStore(tmp_path / "out", scenario, TEXT)
    open_batch(store, specs)

    def full(results):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(store, "write_chunk", full)
    with pytest.raises(StoreWriteFailed) as caught:
        run_batch(specs, store, InProcessExecutor())
    assert caught.value.error.errno == 28
