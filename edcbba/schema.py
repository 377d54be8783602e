"""The results tables: every column, its type and its meaning, defined once.

The run measures (`edcbba.measure`), the results store (`edcbba.store`), the README's
results table and the tests all read these definitions. A column's description is its
glossary entry: where a count stops (agreement or termination) and what it counts.

Column order in ``runs``: identifiers and parameters (`RUN_PARAMETERS`), then one column
per swept dotted key (named as in the scenario), then the measures (`RUN_MEASURES`),
then `ERROR_COLUMNS`.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "AGREEMENT_MEASURES",
    "ERROR_COLUMNS",
    "MACHINE_MEASURES",
    "MISSION_MEASURES",
    "OPTIONAL_TABLES",
    "RUN_DTYPES",
    "RUN_MEASURES",
    "RUN_PARAMETERS",
    "TABLES",
    "TABLE_COLUMNS",
    "Column",
    "table_columns",
]


@dataclass(frozen=True, slots=True)
class Column:
    """One column of a results table.

    Attributes:
        name: The column name.
        dtype: Its pandas dtype (nullable types, so empty measures of a failed run
            keep the column's type).
        meaning: What the value is, with its unit and where counting stops.
    """

    name: str
    dtype: str
    meaning: str


def _columns(*specs: tuple[str, str, str]) -> tuple[Column, ...]:
    return tuple(Column(*spec) for spec in specs)


#: Identifiers and run parameters: the leading columns of a run's row.
RUN_PARAMETERS = _columns(
    ("run_id", "string", "stable hash of every parameter of the run and its replicate"),
    ("scenario", "string", "the scenario's name"),
    ("replicate", "Int64", "replicate index; selects the random streams"),
    ("seed", "Int64", "the scenario's seed"),
    ("protocol", "string", "algorithm.protocol as written, parameters included"),
    ("mode", "string", "sync (lock-step rounds) or async (no rounds)"),
    ("n_agents", "Int64", "N_a"),
    ("n_tasks", "Int64", "N_t"),
    ("bundle_size", "Int64", "K"),
    ("range_m", "Float64", "communication range of the channel, m"),
    ("bitrate_bps", "Float64", "PHY bit rate, bit/s"),
    ("loss_model", "string", "none, bernoulli, gilbert_elliott or gilbert_elliott_time"),
    ("loss_p", "Float64", "the Bernoulli loss parameter p as configured"),
    ("loss_mean", "Float64", "long-run fraction of link-packets the loss model drops"),
    ("reception", "string", "ideal, unit_disk or sinr"),
    ("mac", "string", "none, jitter, csma or csma_802154"),
)

#: What a run measured, after the swept columns.
RUN_MEASURES = _columns(
    ("converged", "boolean", "the oracle held at some point (every agent agrees, no conflict)"),
    ("convergence_round", "Int64", "first round whose start state satisfies the oracle"),
    ("convergence_time_s", "Float64", "simulated time of agreement, s"),
    ("rounds", "Int64", "the round at whose start the run ended (async: time in round_s)"),
    ("frames", "Int64", "frames that started on the air before agreement (NA: never agreed)"),
    ("frames_total", "Int64", "frames on the air up to termination"),
    ("frame_bytes", "Int64", "on-air bytes of the frames before agreement (NA: never agreed)"),
    ("frame_bytes_total", "Int64", "on-air bytes of the frames up to termination"),
    ("airtime_s", "Float64", "summed airtime of the frames before agreement, s (NA: never agreed)"),
    ("airtime_s_total", "Float64", "summed airtime of the frames up to termination, s"),
    ("broadcasts", "Int64", "full messages sent before agreement (NA: never agreed)"),
    ("broadcasts_total", "Int64", "full messages sent up to termination"),
    ("digests", "Int64", "digest beacons sent before agreement (NA: never agreed)"),
    ("digests_total", "Int64", "digest beacons sent up to termination"),
    ("message_bytes", "Int64", "size of one full message, bytes"),
    ("digest_bytes", "Int64", "size of one digest beacon, bytes"),
    ("bytes_sent", "Int64", "message bytes sent before agreement (NA: never agreed)"),
    ("bytes_sent_total", "Int64", "message bytes sent up to termination"),
    ("transmissions", "Int64", "messages that went on the air up to termination"),
    ("receptions", "Int64", "deliveries into receivers' inboxes"),
    ("drops_range", "Int64", "receivers out of range (or below threshold by mean power)"),
    ("drops_loss", "Int64", "receivers the loss model dropped"),
    ("drops_collision", "Int64", "receivers lost to overlapping signals"),
    ("drops_half_duplex", "Int64", "receivers that were transmitting"),
    ("drops_sensitivity", "Int64", "receivers whose faded power was below sensitivity"),
    ("drops_sinr", "Int64", "receivers whose SINR fell below the threshold"),
    ("drops_mac_give_up", "Int64", "messages dropped by 802.15.4 CSMA-CA after busy CCAs"),
    ("drops_superseded", "Int64", "messages replaced in the send queue before they started"),
    ("topology_changes", "Int64", "link state changes of the graph sampled every 0.1 s"),
    ("busy_fraction", "Float64", "fraction of time at least one frame was on the air"),
    ("total_score", "Float64", "sum over agents of their final paths' scores"),
    ("total_distance_m", "Float64", "sum over agents of their final paths' lengths, m"),
    ("assigned_tasks", "Int64", "distinct tasks in some agent's final path"),
    ("n_min", "Int64", "min(N_t, K N_a)"),
    ("conflicts", "Int64", "tasks held in the final bundles of two or more agents"),
    ("disagreements", "Int64", "tasks on which not every agent names the same winner"),
    ("unassigned_claims", "Int64", "winner entries that name no agent, over all agents"),
    ("diameter", "Int64", "hop diameter of the communication graph (empty if disconnected)"),
    ("round_bound", "Int64", "N_min * D, the paper's convergence bound in rounds"),
    ("tasks_total", "Int64", "mission: tasks that arrived before its end (NA: no mission)"),
    ("tasks_completed", "Int64", "mission: tasks whose service ended before the mission's end"),
    ("tasks_unfinished", "Int64", "mission: tasks_total - tasks_completed"),
    ("tasks_served_twice", "Int64", "mission: tasks whose service two or more agents started"),
    (
        "reward_realised",
        "Float64",
        "mission: sum over completed tasks of value exp(-discount (start - reference))",
    ),
    (
        "assignment_latency_mean_s",
        "Float64",
        "mission: mean over tasks of (first agreement on a live winner - arrival), s",
    ),
    ("assignment_latency_max_s", "Float64", "mission: the largest of those latencies, s"),
    ("agents_failed", "Int64", "mission: agents that crashed"),
    (
        "failures_presumed",
        "Int64",
        "mission: (agent, neighbour) presumptions of failure after failure_timeout_s",
    ),
    ("false_presumptions", "Int64", "mission: presumptions of an agent that was alive"),
    (
        "liveness_beacons",
        "Int64",
        "mission: digests sent only to show an agent is alive (in digests_total too)",
    ),
    ("wall_time_s", "Float64", "wall-clock time of the run on its worker, s"),
    (
        "agent_round_mean_s",
        "Float64",
        "algorithm.time_agents: one agent's compute time in one round (its consensus and "
        "its bundle, computed alone), mean over every agent and round up to termination, "
        "s; NA when not timed",
    ),
    (
        "agent_round_max_s",
        "Float64",
        "algorithm.time_agents: the largest of those times, s; NA when not timed",
    ),
)

#: Measures of the machine rather than the run: they differ between two runs of the
#: same scenario and seed, and every other column does not.
MACHINE_MEASURES = ("wall_time_s", "agent_round_mean_s", "agent_round_max_s")

#: A failed run's error and traceback; last in every runs table.
ERROR_COLUMNS = _columns(
    ("error", "string", "the exception a failed run raised (empty if it completed)"),
    ("error_details", "string", "its traceback"),
)

#: The other tables, column by column, in order.
TABLE_COLUMNS: dict[str, tuple[Column, ...]] = {
    "assignments": _columns(
        ("run_id", "string", "the run"),
        ("agent", "Int64", "agent id"),
        ("order", "Int64", "position in the agent's final path"),
        ("task", "Int64", "task id"),
        ("bid", "Float64", "the agent's winning bid on the task"),
        ("start_s", "Float64", "when the agent plans to start the task's service, s"),
    ),
    "worlds": _columns(
        ("run_id", "string", "the run"),
        ("kind", "string", "agent or task"),
        ("id", "Int64", "agent or task id"),
        ("x", "Float64", "position, m"),
        ("y", "Float64", "position, m"),
    ),
    "rounds": _columns(
        ("run_id", "string", "the run"),
        ("round", "Int64", "round index (async: slices of round_s)"),
        ("broadcasts", "Int64", "full messages sent in the round"),
        ("digests", "Int64", "digest beacons sent in the round"),
        ("changed_agents", "Int64", "agents whose bids or winners changed (sync only)"),
    ),
    # Present iff the scenario is a mission; one row per task.
    "tasks": _columns(
        ("run_id", "string", "the run (tasks.parquet: only for a mission)"),
        ("task", "Int64", "task id (the world's tasks first, then arrivals in time order)"),
        ("arrival_s", "Float64", "when the task became known, s"),
        (
            "first_assigned_s",
            "Float64",
            "first round start at which every live agent named one live winner (NA: never)",
        ),
        ("completed_s", "Float64", "when its first completed service ended (NA: unfinished)"),
        ("agent", "Int64", "the agent that completed it (NA: unfinished)"),
        ("reward", "Float64", "the reward earned (0: unfinished)"),
        ("services", "Int64", "services of it started (2 or more: served twice)"),
    ),
    # Present iff the scenario is a mission; one row per event, in time order.
    "events": _columns(
        ("run_id", "string", "the run (events.parquet: only for a mission)"),
        ("t_s", "Float64", "simulated time, s"),
        (
            "kind",
            "string",
            "task_arrival, agent_join, agent_failure, service_start, service_end, "
            "service_lost (its agent crashed), task_dropped (reached after its deadline), "
            "failure_presumed (agent presumed peer failed)",
        ),
        ("agent", "Int64", "the agent (NA for task_arrival)"),
        ("task", "Int64", "the task (NA where none)"),
        ("peer", "Int64", "failure_presumed: the agent presumed failed"),
    ),
    # Present iff the batch ran with --trace; one row per frame and receiver.
    "frames": _columns(
        ("run_id", "string", "the run (frames.parquet: only in a batch run with --trace)"),
        ("frame", "Int64", "frame sequence number in the run, in start order, from 0"),
        ("message", "Int64", "message sequence number in the run (= frame unless fragmented)"),
        ("t_start_s", "Float64", "simulated time the frame started, s"),
        ("t_end_s", "Float64", "simulated time the frame ended (start + airtime), s"),
        ("sender", "Int64", "sending agent"),
        ("kind", "string", "full (state message) or digest (beacon)"),
        ("bytes", "Int64", "on-air frame size, header included"),
        ("receiver", "Int64", "receiving agent: every agent but the sender"),
        (
            "outcome",
            "string",
            "delivered, range, sensitivity, half_duplex, collision, sinr, loss, or "
            "unfinished (the frame's message had not finished when the run ended)",
        ),
    ),
}

#: Every table of a results folder.
TABLES = ("runs", *TABLE_COLUMNS)

#: Tables a results folder holds only sometimes (``frames``: a batch run with --trace;
#: ``tasks`` and ``events``: a mission).
OPTIONAL_TABLES = ("tasks", "events", "frames")

#: The run measures of mission mode: NA in an allocation-only run.
MISSION_MEASURES = (
    "tasks_total", "tasks_completed", "tasks_unfinished", "tasks_served_twice",
    "reward_realised", "assignment_latency_mean_s", "assignment_latency_max_s",
    "agents_failed", "failures_presumed", "false_presumptions", "liveness_beacons",
)  # fmt: skip

#: The measures counted up to agreement: NA in a run that never agreed, so that every
#: mean of one is a mean over the runs that agreed (reports say n/N beside it).
AGREEMENT_MEASURES = (
    "convergence_round",
    "convergence_time_s",
    "frames",
    "frame_bytes",
    "airtime_s",
    "broadcasts",
    "digests",
    "bytes_sent",
)

#: Column types of runs.parquet, for every known column.
RUN_DTYPES: dict[str, str] = {
    c.name: c.dtype for c in (*RUN_PARAMETERS, *RUN_MEASURES, *ERROR_COLUMNS)
}


def table_columns(name: str) -> list[str]:
    """The column names of one of the fixed-column tables, in order."""
    return [c.name for c in TABLE_COLUMNS[name]]


#: The README's results-columns block lies between these two lines.
README_BEGIN = "<!-- results columns: generated by python -m edcbba.schema -->"
README_END = "<!-- end of results columns -->"


_SWEPT = "one column per swept dotted key, with the value as the scenario resolved it"


def markdown_columns() -> str:
    """Every table's columns as markdown: one table per results file, one row per column."""
    lines = []
    swept = Column("<swept keys>", "as given", _SWEPT)
    tables = {"runs": (*RUN_PARAMETERS, swept, *RUN_MEASURES, *ERROR_COLUMNS), **TABLE_COLUMNS}
    for name, columns in tables.items():
        lines += [f"`{name}.parquet`:", "", "| column | type | meaning |", "|---|---|---|"]
        lines += [f"| `{c.name}` | {c.dtype} | {c.meaning} |" for c in columns]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def readme_block(text: str) -> str:
    """The results-columns block of a README's text, markers excluded."""
    begin, end = text.index(README_BEGIN), text.index(README_END)
    return text[begin + len(README_BEGIN) : end].strip("\n") + "\n"


def main() -> None:
    """``python -m edcbba.schema [README.md]``: print the block, or rewrite it in place."""
    import sys
    from pathlib import Path

    block = markdown_columns()
    if len(sys.argv) < 2:
        sys.stdout.write(block)
        return
    path = Path(sys.argv[1])
    text = path.read_text(encoding="utf-8")
    begin, end = text.index(README_BEGIN), text.index(README_END)
    path.write_text(text[: begin + len(README_BEGIN)] + "\n" + block + text[end:], encoding="utf-8")


if __name__ == "__main__":
    main()
