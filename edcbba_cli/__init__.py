"""The ``edcbba`` command line, above the simulator (:mod:`edcbba`) and its reports.

Each command parses and checks its arguments, calls the layer that does the work
(:mod:`edcbba` for runs, :mod:`analysis` for reports and summaries) and prints what came
of it; the decisions (which report, which runs, what a summary holds) belong to those
layers.
"""

from edcbba_cli.app import app, main

__all__ = ["app", "main"]
