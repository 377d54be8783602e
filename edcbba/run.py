"""One run, end to end: spec -> simulate -> measure.

``run_one`` has no I/O. It returns plain rows for the results store. The three steps
live in `edcbba.spec`, `edcbba.simulate` and `edcbba.measure`; their names are
re-exported here.
"""

from __future__ import annotations

import time

from edcbba.measure import RunResult, failed_result, measure, spec_columns
from edcbba.outcome import Outcome
from edcbba.simulate import simulate
from edcbba.spec import STREAMS, RunSpec, replicate_streams

__all__ = [
    "STREAMS",
    "Outcome",
    "RunResult",
    "RunSpec",
    "failed_result",
    "measure",
    "replicate_streams",
    "run_one",
    "simulate",
    "spec_columns",
]


def run_one(spec: RunSpec, trace: bool = False) -> RunResult:
    """Simulate one run and measure it: every row it adds to the results tables.

    With ``trace`` the result's ``frames`` holds a row per frame and receiver.
    """
    started = time.perf_counter()
    outcome = simulate(spec, trace)
    return measure(spec, outcome, wall_time_s=time.perf_counter() - started)
