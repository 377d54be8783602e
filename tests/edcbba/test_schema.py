"""The results columns are defined once: rows, the store and the README all follow it."""

from __future__ import annotations

from pathlib import Path

from edcbba.experiment import expand
from edcbba.run import run_one
from edcbba.scenario import parse_scenario
from edcbba.schema import (
    ERROR_COLUMNS,
    RUN_DTYPES,
    RUN_MEASURES,
    RUN_PARAMETERS,
    markdown_columns,
    readme_block,
    table_columns,
)
from edcbba.store import tables

README = Path(__file__).parents[2] / "README.md"

SWEPT = """
name: schema
replicates: 1
world: {agents: {count: 3}, tasks: {count: 4}}
algorithm: {protocol: cbba, bundle_size: 1}
channel: {loss: {model: bernoulli, p: 0.1}}
sweep: {algorithm.protocol: [cbba, ed-cbba-digest], channel.loss.p: [0]}
"""


def _names(columns):
    return [c.name for c in columns]


def test_a_run_row_has_the_schema_columns_in_the_schema_order():
    spec = expand(parse_scenario(SWEPT))[1]
    result = run_one(spec)
    expected = (
        _names(RUN_PARAMETERS)
        + ["algorithm.protocol", "channel.loss.p"]
        + _names(RUN_MEASURES)
        + _names(ERROR_COLUMNS)
    )
    assert list(result.run) == expected
    assert result.run["algorithm.protocol"] == "ed-cbba-digest"
    for name in ("assignments", "worlds", "rounds"):
        rows = getattr(result, "world" if name == "worlds" else name)
        assert rows and all(list(row) == table_columns(name) for row in rows)


def test_the_store_gives_every_known_column_its_schema_type():
    results = [run_one(spec) for spec in expand(parse_scenario(SWEPT))]
    frames = tables(results)
    runs = frames["runs"]
    for column, dtype in RUN_DTYPES.items():
        assert str(runs[column].dtype) == dtype, column
    for name in ("assignments", "worlds", "rounds"):
        assert list(frames[name].columns) == table_columns(name)


def test_the_readme_lists_exactly_the_schema_columns():
    assert readme_block(README.read_text(encoding="utf-8")) == markdown_columns(), (
        "README.md's results columns differ from edcbba/schema.py: "
        "run python -m edcbba.schema README.md"
    )
