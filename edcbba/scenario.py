"""The scenario file: a pydantic schema, read in one place, and its sweep expansion.

Every model forbids unknown keys and is frozen, so a typo in a key is an error naming
it and a bad value names the key, the value and what is allowed. Every number is finite
and every integer fits in 64 bits; the limits below keep one run's memory, and a batch's
size, bounded (the README's "Limits of a scenario" lists them with the reasons).
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)

from edcbba.protocols import PROTOCOLS, make_protocol, parse_protocol
from edcbba.scenario_checks import unread_key_errors
from edcbba.scenario_hetero import (
    TypeName,
    TypeSpec,
    check_compatibility,
    check_length,
    counts_from_types,
    expand_types,
    per_entity,
    windows_nonempty,
)
from edcbba.scenario_mission import EventConfig, MissionConfig, check_mission
from edcbba.scenario_mobility import MobilityConfig
from edcbba.scenario_types import (
    INT64_MAX,
    Float,
    NonNegativeFloat,
    Point,
    PositiveFloat,
    PositiveInt,
    RoundCount,
    Strict,
)
from edcbba.scenario_yaml import YamlInputError, parse_yaml, read_yaml, short
from netsim import ChannelConfig, ChannelConfigError, channel_config_from_mapping
from netsim.mobility import ns2_movement_samples


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message names the key, the value and what is allowed."""


#: Most agents: the medium holds several (N_a, N_a) float matrices (32 MB each at 2000).
MAX_AGENTS = 2000
#: Most agent-task cells: the team holds (N_a, N_t) bids and winners, 16 bytes a cell.
MAX_AGENT_TASKS = 10_000_000
#: Largest side of the area, in metres.
MAX_AREA_M = 1e7
#: Most runs in a batch (sweep points x replicates).
MAX_RUNS = 1_000_000
#: Most sweep points (each is one validated scenario, held by a batch).
MAX_SWEEP_POINTS = 10_000
#: Most sweep points x explicit positions: every point holds and validates its own copy.
MAX_POINT_POSITIONS = 1_000_000
#: A scenario's name: one folder name under results/.
NAME_PATTERN = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]{0,99}")


#: One value for every agent or task, or a list with one per agent or task.
PositiveEach = PositiveFloat | Annotated[list[PositiveFloat], Field(min_length=1)]
NonNegativeEach = NonNegativeFloat | Annotated[list[NonNegativeFloat], Field(min_length=1)]
Window = tuple[NonNegativeFloat, NonNegativeFloat]


class AgentsConfig(Strict):
    """The robots: how many, where they start, how fast they fly, how they move."""

    count: Annotated[int, Field(gt=0, le=MAX_AGENTS, strict=True)] = 10
    placement: Literal["chained", "uniform", "explicit"] = "chained"
    link_range_m: PositiveFloat = 10.0
    speed_mps: PositiveEach = 1.0
    positions: list[Point] | None = None
    mobility: MobilityConfig = MobilityConfig()
    types: TypeSpec | None = Field(
        default=None, description="a name for all, one per agent, or counts per type"
    )
    available_s: NonNegativeEach = Field(
        default=0.0, description="the earliest time each agent can start its first task"
    )

    _counts = model_validator(mode="before")(counts_from_types)

    @model_validator(mode="after")
    def _explicit_positions(self) -> AgentsConfig:
        _check_explicit(self.placement, self.positions, self.count, "world.agents")
        _check_types("world.agents", self.types, self.count)
        for key in ("speed_mps", "available_s"):
            check_length("world.agents", key, getattr(self, key), self.count, "agent")
        if self.mobility.samples is not None:
            covered = {int(row[1]) for row in self.mobility.samples}
            bad = [a for a in covered if not 0 <= a < self.count]
            if bad:
                raise ValueError(
                    f"world.agents.mobility.samples: agent {bad[0]} is outside [0, "
                    f"{self.count - 1}]"
                )
            missing = sorted(set(range(self.count)) - covered)
            if missing:
                raise ValueError(
                    f"world.agents.mobility.samples: agent {missing[0]} has no sample; "
                    "every agent needs at least one"
                )
        return self


class TasksConfig(Strict):
    """The tasks: how many, where, what each is worth and how long it takes."""

    count: Annotated[int, Field(gt=0, le=MAX_AGENT_TASKS, strict=True)] = 20
    placement: Literal["uniform", "explicit"] = "uniform"
    value: PositiveEach = 100.0
    duration_s: NonNegativeEach = 0.0
    positions: list[Point] | None = None
    types: TypeSpec | None = Field(
        default=None, description="a name for all, one per task, or counts per type"
    )
    window_s: Window | Annotated[list[Window], Field(min_length=1)] | None = Field(
        default=None, description="[start, end] of service for all tasks, or one per task"
    )
    earliest_s: NonNegativeFloat | None = Field(
        default=None, description="mission mode: service may start this long after arrival"
    )
    deadline_s: NonNegativeFloat | None = Field(
        default=None, description="mission mode: service must start this long after arrival"
    )

    _counts = model_validator(mode="before")(counts_from_types)

    @model_validator(mode="after")
    def _explicit_positions(self) -> TasksConfig:
        _check_explicit(self.placement, self.positions, self.count, "world.tasks")
        _check_types("world.tasks", self.types, self.count)
        for key in ("value", "duration_s", "window_s"):
            check_length("world.tasks", key, getattr(self, key), self.count, "task")
        if self.window_s is not None:
            windows_nonempty("world.tasks", per_entity(self.window_s, self.count, "window_s"))
        if (self.deadline_s or 0.0) < (self.earliest_s or 0.0) and self.deadline_s is not None:
            raise ValueError(
                f"world.tasks.deadline_s = {self.deadline_s} is before earliest_s = "
                f"{self.earliest_s}: the window is empty"
            )
        return self


def _check_types(where: str, types, count: int) -> None:
    if isinstance(types, list) and len(types) != count:
        raise ValueError(
            f"{where}.types has {len(types)} names but {where}.count is {count}: give one "
            "name for all, one per entry, or counts per type"
        )
    if isinstance(types, dict) and sum(types.values()) != count:
        raise ValueError(
            f"{where}.types counts {sum(types.values())} but {where}.count is {count}"
        )


def _check_explicit(placement: str, positions: list[Point] | None, count: int, where: str) -> None:
    if placement == "explicit":
        if positions is None:
            raise ValueError(f"placement 'explicit' needs {where}.positions: a list of [x, y]")
        if len(positions) != count:
            raise ValueError(
                f"{where}.positions has {len(positions)} points but {where}.count is {count}"
            )
    elif positions is not None:
        raise ValueError(f"{where}.positions is only allowed with placement 'explicit'")


class WorldConfig(Strict):
    """The area, the agents and the tasks."""

    area_m: tuple[
        Annotated[Float, Field(gt=0, le=MAX_AREA_M)], Annotated[Float, Field(gt=0, le=MAX_AREA_M)]
    ] = (100.0, 100.0)
    agents: AgentsConfig = AgentsConfig()
    tasks: TasksConfig = TasksConfig()
    compatibility: dict[TypeName, list[TypeName]] | None = Field(
        default=None, description="agent type -> the task types it may serve (default: all)"
    )

    @model_validator(mode="after")
    def _inside_area(self) -> WorldConfig:
        check_compatibility(
            self.compatibility,
            expand_types(self.agents.types, self.agents.count),
            expand_types(self.tasks.types, self.tasks.count),
        )
        width, height = self.area_m
        for where, cfg in (("agents", self.agents), ("tasks", self.tasks)):
            for n, (x, y) in enumerate(cfg.positions or []):
                if not (0 <= x <= width and 0 <= y <= height):
                    raise ValueError(
                        f"world.{where}.positions[{n}] = [{x}, {y}] lies outside "
                        f"area_m [{width}, {height}]"
                    )
        cells = self.agents.count * self.tasks.count
        if cells > MAX_AGENT_TASKS:
            raise ValueError(
                f"world.agents.count x world.tasks.count = {self.agents.count} x "
                f"{self.tasks.count} = {cells}: at most {MAX_AGENT_TASKS} (the team holds "
                "(N_a, N_t) tables)"
            )
        _check_chain(self)
        return self


def _check_chain(world: WorldConfig) -> None:
    """Chained placement redraws until a point falls in the area: it must often."""
    agents = world.agents
    if agents.placement != "chained" or agents.count < 2:
        return
    width, height = world.area_m
    radius = agents.link_range_m
    # Fraction of the link disk inside the area, for a parent in a corner, >= 1/1000.
    if min(width, radius) * min(height, radius) < 4e-3 * math.pi * radius**2:
        raise ValueError(
            f"world.agents.link_range_m = {radius} is too large for area_m "
            f"[{width}, {height}]: chained placement would redraw almost every point; "
            "give a link range at most a few times the area's sides"
        )


class AlgorithmConfig(Strict):
    """Which protocol, in which execution mode, with which limits."""

    protocol: str = "ed-cbba"
    params: dict[str, Any] = Field(
        default_factory=dict, description="the protocol's own parameters (edcbba protocols)"
    )
    mode: Literal["sync", "async"] = "sync"
    min_interval_s: PositiveFloat = Field(
        default=0.05, description="async mode: shortest time between two sends of an agent"
    )
    bundle_size: PositiveInt = 2
    discount_per_s: NonNegativeFloat = 0.01
    round_s: PositiveFloat = 1.0
    max_rounds: RoundCount = 500
    termination: Literal["quiet", "oracle", "rounds"] = "quiet"
    quiet_rounds: RoundCount | None = Field(
        default=None, description="rounds without change that end a run; default N_a"
    )
    rounds: RoundCount | None = Field(
        default=None, description="run length for termination 'rounds'"
    )
    failure_timeout_s: PositiveFloat | None = Field(
        default=None,
        description="mission mode: a neighbour silent this long is taken for failed",
    )
    time_agents: bool = Field(
        default=False,
        description="sync mode: time each agent's consensus and bundle on its own, for "
        "agent_round_mean_s and agent_round_max_s (the run is computed agent by agent: "
        "the same results, slower)",
    )

    @field_validator("protocol")
    @classmethod
    def _known_protocol(cls, value: str) -> str:
        name, _ = parse_protocol(value)
        if name not in PROTOCOLS:
            raise ValueError(f"unknown protocol; allowed: {', '.join(sorted(PROTOCOLS))}")
        return value

    @model_validator(mode="after")
    def _protocol_params(self) -> AlgorithmConfig:
        # The string's own parameters first, so an error is blamed where it was written.
        for where, params in (("algorithm.protocol", None), ("algorithm.params", self.params)):
            try:
                make_protocol(self.protocol, params)
            except (ValueError, TypeError, OverflowError) as exc:
                raise ValueError(f"{where} = {short(self.protocol)}: {exc}") from None
        return self

    @model_validator(mode="after")
    def _rounds_given(self) -> AlgorithmConfig:
        if self.termination == "rounds" and self.rounds is None:
            raise ValueError("termination 'rounds' needs algorithm.rounds")
        return self


#: Keys that describe the batch rather than a run, so they cannot be swept.
_UNSWEEPABLE = {"name", "seed", "replicates", "sweep"}


class Scenario(Strict):
    """A scenario file: one world model, one algorithm, one channel, swept and replicated."""

    name: str = "scenario"
    seed: Annotated[int, Field(ge=0, le=INT64_MAX, strict=True)] = 1
    replicates: Annotated[int, Field(gt=0, le=MAX_RUNS, strict=True)] = 1
    world: WorldConfig = WorldConfig()
    algorithm: AlgorithmConfig = AlgorithmConfig()
    channel: dict[str, Any] = Field(
        default_factory=dict,
        description="the radio channel; keys, presets and defaults are netsim's "
        "(netsim.channel_config_from_mapping)",
    )
    mission: MissionConfig | None = None
    events: Annotated[list[EventConfig], Field(max_length=10_000)] = Field(default_factory=list)
    sweep: dict[str, list[Any]] = Field(default_factory=dict)

    # The channel section parsed by netsim, once, when the scenario is validated.
    _channel_config: ChannelConfig = PrivateAttr()

    @model_validator(mode="after")
    def _channel_valid(self) -> Scenario:
        # netsim validates the channel section: it is the one owner of its keys.
        try:
            self._channel_config = channel_config_from_mapping(self.channel)
        except ChannelConfigError as exc:
            raise ValueError(str(exc)) from None
        return self

    @model_validator(mode="after")
    def _mission_rules(self) -> Scenario:
        check_mission(self, MAX_AGENTS, MAX_AGENT_TASKS)
        return self

    @field_validator("name")
    @classmethod
    def _safe_name(cls, name: str) -> str:
        if not NAME_PATTERN.fullmatch(name):
            raise ValueError(
                "a name is one folder name under results/: 1 to 100 letters, digits, "
                "'-', '_' or '.', not starting with '.'"
            )
        return name

    @property
    def channel_config(self) -> ChannelConfig:
        """The medium's configuration: the preset, if any, with the given keys over it."""
        return self._channel_config

    @field_validator("sweep")
    @classmethod
    def _sweep_lists(cls, sweep: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in sweep.items():
            if not values:
                raise ValueError(f"sweep.{short(key)} is an empty list; give at least one value")
            if key.split(".")[0] in _UNSWEEPABLE:
                raise ValueError(f"sweep.{short(key)}: '{short(key, 40)}' cannot be swept")
        points = math.prod(len(values) for values in sweep.values())
        if points > MAX_SWEEP_POINTS:
            sizes = " x ".join(str(len(values)) for values in sweep.values())
            raise ValueError(
                f"{sizes} = {points} sweep points: at most {MAX_SWEEP_POINTS} "
                "(each point is one validated scenario held in memory)"
            )
        return sweep

    @property
    def n_points(self) -> int:
        """Number of sweep points, computed without building them."""
        return math.prod(len(values) for values in self.sweep.values())

    @property
    def n_runs(self) -> int:
        """Number of runs in the batch (sweep points x replicates), without building them."""
        return self.n_points * self.replicates

    def run_settings(self) -> list[tuple[dict[str, Any], Scenario]]:
        """Every point of the sweep: ``(swept values, scenario with them applied)``.

        Raises:
            ScenarioError: a swept key that does not exist or a value it cannot take.
        """
        return list(self.iter_settings())

    def iter_settings(self) -> Iterator[tuple[dict[str, Any], Scenario]]:
        """The points of `run_settings`, in the same order, one at a time."""
        base = self.model_dump(mode="python")
        base["sweep"] = {}
        keys = list(self.sweep)
        for key in keys:
            _set_dotted(copy.deepcopy(base), key)  # an unknown key fails before any point
        for combo in itertools.product(*(self.sweep[k] for k in keys)):
            data = copy.deepcopy(base)
            for key, value in zip(keys, combo, strict=True):
                _set_dotted(data, key)[key.split(".")[-1]] = value
            swept = dict(zip(keys, combo, strict=True))
            try:
                resolved = Scenario.model_validate(data)
            except ValidationError as exc:
                raise ScenarioError(_format_validation(exc, prefix="", swept=swept)) from None
            yield swept, resolved


def _set_dotted(data: dict[str, Any], key: str) -> dict[str, Any]:
    """The dict that holds the last part of a dotted key; error if any part is unknown."""
    node: Any = data
    parts = key.split(".")
    # Open sections: their keys are checked by their owners (netsim, the protocol).
    open_section = parts[0] == "channel" or parts[:2] == ["algorithm", "params"]
    for depth, part in enumerate(parts):
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            # A list item (``events.0.rate_per_s``) by its index.
            if depth == len(parts) - 1:
                raise ScenarioError(f"sweep key '{key}': sweep a key of the item, not the item")
            node = node[int(part)]
            continue
        if open_section and isinstance(node, dict) and part not in node and depth > 0:
            if depth < len(parts) - 1:
                node[part] = {}
            else:
                return node
        if not isinstance(node, dict) or part not in node:
            known = ", ".join(sorted(node)) if isinstance(node, dict) else "none"
            where = ".".join(parts[:depth]) or "the top level"
            raise ScenarioError(
                f"sweep key '{key}': '{part}' is not a key of {where}; allowed: {known}"
            )
        if depth < len(parts) - 1:
            node = node[part]
    return node


def _format_validation(exc: ValidationError, prefix: str = "", swept: dict | None = None) -> str:
    lines = []
    for err in exc.errors():
        loc = ".".join(short(p, 60) if not isinstance(p, str) else p for p in err["loc"])
        loc = ".".join(p for p in loc.split(".") if not p.startswith("function-"))
        loc = loc.replace(".[key]", " (a key)")
        key = prefix + short(loc, 120).strip("'") if loc else "scenario"
        msg = err["msg"].removeprefix("Value error, ")
        if msg.startswith(("channel.", "world.", "algorithm.")):
            lines.append(msg)  # a check of a whole section; its message names the key
        elif isinstance(err["input"], dict) and err["type"] != "extra_forbidden":
            lines.append(f"{key}: {msg}")  # never echo a whole section
        elif err["type"] == "extra_forbidden":
            allowed = _allowed_keys(err["loc"][:-1])
            lines.append(f"{key}: unknown key (value {short(err['input'])}); allowed: {allowed}")
        elif err["type"] == "missing":
            lines.append(f"{key}: required key is missing")
        else:
            lines.append(f"{key} = {short(err['input'])}: {msg}")
    text = "; ".join(dict.fromkeys(lines))
    if swept:
        text += (
            " (with sweep values " + ", ".join(f"{k}={short(v)}" for k, v in swept.items()) + ")"
        )
    return _cap(text)


def _allowed_keys(loc: tuple[Any, ...]) -> str:
    """The keys of the section at `loc` (``("world", "agents")``), for an unknown key."""
    model: Any = Scenario
    for part in loc:
        field = model.model_fields.get(part) if isinstance(part, str) else None
        inner = getattr(field, "annotation", None)
        if not (isinstance(inner, type) and issubclass(inner, BaseModel)):
            return "see the README"
        model = inner
    return ", ".join(model.model_fields)


def _cap(text: str, limit: int = 2000) -> str:
    """One line, at most `limit` characters."""
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def parse_scenario(text: str, source: str = "scenario") -> Scenario:
    """Validate YAML text as a scenario, sweep included.

    Raises:
        ScenarioError: unreadable YAML or an invalid key or value.
    """
    try:
        data = parse_yaml(text)
    except YamlInputError as exc:
        raise ScenarioError(_cap(f"{source}: {exc}")) from None
    return _validate_data(data, source)


#: A mobility trace file is read whole: at most this many bytes.
MAX_TRACE_BYTES = 16 * 1024 * 1024


def _inline_trace_file(data: dict, source: str) -> None:
    """A mobility trace file becomes ``samples``, so the scenario carries its trace.

    ``world.agents.mobility.file`` is a CSV of ``t_s, agent, x, y`` rows or an ns-2
    movement file (setdest, BonnMotion's ns-2 export), relative to the scenario's folder.
    """
    world = data.get("world")
    agents = world.get("agents") if isinstance(world, dict) else None
    mobility = agents.get("mobility") if isinstance(agents, dict) else None
    if not isinstance(mobility, dict) or "file" not in mobility:
        return
    key = "world.agents.mobility.file"
    name = mobility.pop("file")
    if "samples" in mobility:
        raise ScenarioError(f"{source}: {key} = {short(name)} and samples: give one of them")
    path = Path(source).parent / str(name)
    try:
        if path.stat().st_size > MAX_TRACE_BYTES:
            raise ScenarioError(f"{source}: {key} = {short(name)}: at most {MAX_TRACE_BYTES} bytes")
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(
            f"{source}: {key} = {short(name)}: cannot read it ({exc.strerror})"
        ) from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{source}: {key} = {short(name)}: not UTF-8 text") from None
    if text.lstrip().startswith(("$node_", "$ns_", "#")) and "$node_" in text:
        try:
            mobility["samples"] = [list(row) for row in ns2_movement_samples(text)]
        except ValueError as exc:
            raise ScenarioError(f"{source}: {key} = {short(name)}: {exc}") from None
        return
    rows = []
    reader = csv.DictReader(io.StringIO(text))
    if reader.fieldnames is None or not {"t_s", "agent", "x", "y"} <= set(reader.fieldnames):
        raise ScenarioError(f"{source}: {key} = {short(name)}: needs the columns t_s, agent, x, y")
    for line, row in enumerate(reader, start=2):
        try:
            rows.append([float(row["t_s"]), int(row["agent"]), float(row["x"]), float(row["y"])])
        except (TypeError, ValueError):
            raise ScenarioError(
                f"{source}: {key} = {short(name)}, line {line}: t_s, agent, x, y must be numbers"
            ) from None
    mobility["samples"] = rows


def _validate_data(data: Any, source: str) -> Scenario:
    if data is None or data == {}:
        raise ScenarioError(
            f"{source}: empty scenario; give at least name, world and algorithm "
            "(see scenarios/quick.yaml)"
        )
    if not isinstance(data, dict):
        raise ScenarioError(
            f"{source}: the top level must be a mapping of keys, got {type(data).__name__} "
            f"{short(data)}"
        )
    _inline_trace_file(data, source)
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(_cap(f"{source}: {_format_validation(exc)}")) from None
    if scenario.n_runs > MAX_RUNS:
        raise ScenarioError(
            f"{source}: {scenario.n_points} sweep points x {scenario.replicates} replicates "
            f"= {scenario.n_runs} runs: at most {MAX_RUNS} runs in one scenario"
        )
    positions = _most_positions(scenario)
    if positions and scenario.n_points * positions > MAX_POINT_POSITIONS:
        raise ScenarioError(
            f"{source}: {scenario.n_points} sweep points x {positions} explicit positions "
            f"and trace samples = {scenario.n_points * positions}: at most "
            f"{MAX_POINT_POSITIONS} (each point holds its own copy of them)"
        )
    try:
        check_sweep(scenario)  # a bad sweep or an unread key fails now, not mid-batch
    except ScenarioError as exc:
        raise ScenarioError(_cap(f"{source}: {exc}")) from None
    return scenario


def _most_positions(scenario: Scenario) -> int:
    """The most explicit positions a sweep point can hold (written or swept)."""
    total = 0
    for where in ("agents", "tasks"):
        values = scenario.sweep.get(f"world.{where}.positions")
        if values is None:
            values = [getattr(scenario.world, where).positions]
        total += max(len(v) if isinstance(v, list) else 0 for v in values)
    # Trace samples are held by every point too.
    samples = scenario.world.agents.mobility.samples
    return total + (len(samples) if samples else 0)


def load_scenario(path: str | Path) -> tuple[Scenario, str]:
    """Read and validate a scenario file; returns it and its text.

    Raises:
        ScenarioError: missing or unreadable file, bad YAML, invalid key or value.
    """
    try:
        data, text = read_yaml(path)
    except YamlInputError as exc:
        raise ScenarioError(_cap(str(exc))) from None
    return _validate_data(data, str(path)), text


def check_sweep(scenario: Scenario) -> None:
    """Build every sweep point once (not kept) and check that every key is read.

    Raises:
        ScenarioError: a swept key that does not exist, a value it cannot take, or a key
            that no run of the scenario reads.
    """
    points = (resolved for _, resolved in scenario.iter_settings())
    messages = unread_key_errors(scenario, points)
    if messages:
        raise ScenarioError("; ".join(messages))
