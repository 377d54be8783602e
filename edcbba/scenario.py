"""The scenario file: a pydantic schema, read in one place, and its sweep expansion.

Every model forbids unknown keys and is frozen, so a typo in a key is an error naming
it and a bad value names the key, the value and what is allowed.
"""

from __future__ import annotations

import copy
import itertools
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)

from edcbba.protocols import PROTOCOLS, make_protocol, parse_protocol
from netsim import ChannelConfig, ChannelConfigError, channel_config_from_mapping


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message names the key, the value and what is allowed."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Point = tuple[float, float]
PositiveInt = Annotated[int, Field(gt=0, strict=True)]
PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]
Probability = Annotated[float, Field(ge=0, le=1)]


class AgentsConfig(_Strict):
    """The robots: how many, where they start, how fast they fly."""

    count: PositiveInt = 10
    placement: Literal["chained", "uniform", "explicit"] = "chained"
    link_range_m: PositiveFloat = 10.0
    speed_mps: PositiveFloat = 1.0
    positions: list[Point] | None = None

    @model_validator(mode="after")
    def _explicit_positions(self) -> AgentsConfig:
        _check_explicit(self.placement, self.positions, self.count, "world.agents")
        return self


class TasksConfig(_Strict):
    """The tasks: how many, where, what each is worth and how long it takes."""

    count: PositiveInt = 20
    placement: Literal["uniform", "explicit"] = "uniform"
    value: PositiveFloat = 100.0
    duration_s: NonNegativeFloat = 0.0
    positions: list[Point] | None = None

    @model_validator(mode="after")
    def _explicit_positions(self) -> TasksConfig:
        _check_explicit(self.placement, self.positions, self.count, "world.tasks")
        return self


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


class WorldConfig(_Strict):
    """The area, the agents and the tasks."""

    area_m: tuple[PositiveFloat, PositiveFloat] = (100.0, 100.0)
    agents: AgentsConfig = AgentsConfig()
    tasks: TasksConfig = TasksConfig()

    @model_validator(mode="after")
    def _inside_area(self) -> WorldConfig:
        width, height = self.area_m
        for where, cfg in (("agents", self.agents), ("tasks", self.tasks)):
            for n, (x, y) in enumerate(cfg.positions or []):
                if not (0 <= x <= width and 0 <= y <= height):
                    raise ValueError(
                        f"world.{where}.positions[{n}] = [{x}, {y}] lies outside "
                        f"area_m [{width}, {height}]"
                    )
        return self


class AlgorithmConfig(_Strict):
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
    max_rounds: PositiveInt = 500
    termination: Literal["quiet", "oracle", "rounds"] = "quiet"
    quiet_rounds: PositiveInt | None = Field(
        default=None, description="rounds without change that end a run; default N_a"
    )
    rounds: PositiveInt | None = Field(
        default=None, description="run length for termination 'rounds'"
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
        try:
            make_protocol(self.protocol, self.params)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"algorithm.params: {exc}") from None
        return self

    @model_validator(mode="after")
    def _rounds_given(self) -> AlgorithmConfig:
        if self.termination == "rounds" and self.rounds is None:
            raise ValueError("termination 'rounds' needs algorithm.rounds")
        return self


#: Keys that describe the batch rather than a run, so they cannot be swept.
_UNSWEEPABLE = {"name", "seed", "replicates", "sweep"}


class Scenario(_Strict):
    """A scenario file: one world model, one algorithm, one channel, swept and replicated."""

    name: str = "scenario"
    seed: Annotated[int, Field(ge=0, strict=True)] = 1
    replicates: PositiveInt = 1
    world: WorldConfig = WorldConfig()
    algorithm: AlgorithmConfig = AlgorithmConfig()
    channel: dict[str, Any] = Field(
        default_factory=dict,
        description="the radio channel; keys, presets and defaults are netsim's "
        "(netsim.channel_config_from_mapping)",
    )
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

    @property
    def channel_config(self) -> ChannelConfig:
        """The medium's configuration: the preset, if any, with the given keys over it."""
        return self._channel_config

    @field_validator("sweep")
    @classmethod
    def _sweep_lists(cls, sweep: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in sweep.items():
            if not values:
                raise ValueError(f"sweep.{key} is an empty list; give at least one value")
            if key.split(".")[0] in _UNSWEEPABLE:
                raise ValueError(f"sweep.{key}: '{key}' cannot be swept")
        return sweep

    def run_settings(self) -> list[tuple[dict[str, Any], Scenario]]:
        """Every point of the sweep: ``(swept values, scenario with them applied)``.

        Raises:
            ScenarioError: a swept key that does not exist or a value it cannot take.
        """
        base = self.model_dump(mode="python")
        base["sweep"] = {}
        keys = list(self.sweep)
        points = []
        for combo in itertools.product(*(self.sweep[k] for k in keys)):
            data = copy.deepcopy(base)
            for key, value in zip(keys, combo, strict=True):
                _set_dotted(data, key)[key.split(".")[-1]] = value
            try:
                resolved = Scenario.model_validate(data)
            except ValidationError as exc:
                raise ScenarioError(
                    _format_validation(exc, prefix="", swept=dict(zip(keys, combo, strict=True)))
                ) from None
            points.append((dict(zip(keys, combo, strict=True)), resolved))
        return points


def _set_dotted(data: dict[str, Any], key: str) -> dict[str, Any]:
    """The dict that holds the last part of a dotted key; error if any part is unknown."""
    node: Any = data
    parts = key.split(".")
    # Open sections: their keys are checked by their owners (netsim, the protocol).
    open_section = parts[0] == "channel" or parts[:2] == ["algorithm", "params"]
    for depth, part in enumerate(parts):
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
        loc = ".".join(str(p) for p in err["loc"] if not str(p).startswith("function-"))
        key = prefix + loc if loc else "scenario"
        msg = err["msg"].removeprefix("Value error, ")
        if msg.startswith("channel."):
            lines.append(msg)
            continue
        if err["type"] == "extra_forbidden":
            lines.append(f"{key}: unknown key (value {err['input']!r})")
        elif err["type"] == "missing":
            lines.append(f"{key}: required key is missing")
        else:
            lines.append(f"{key} = {err['input']!r}: {msg}")
    text = "; ".join(lines)
    if swept:
        text += " (with sweep values " + ", ".join(f"{k}={v!r}" for k, v in swept.items()) + ")"
    return text


def parse_scenario(text: str, source: str = "scenario") -> Scenario:
    """Validate YAML text as a scenario, sweep included.

    Raises:
        ScenarioError: unreadable YAML or an invalid key or value.
    """
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{source}: not readable as YAML: {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: the top level must be a mapping of keys, got {data!r}")
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(f"{source}: {_format_validation(exc)}") from None
    scenario.run_settings()  # a bad sweep fails now, not mid-batch
    return scenario


def load_scenario(path: str | Path) -> tuple[Scenario, str]:
    """Read and validate a scenario file; returns it and its text.

    Raises:
        ScenarioError: missing or unreadable file, bad YAML, invalid key or value.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"scenario file {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"scenario file {str(path)!r} cannot be read: {exc}") from None
    return parse_scenario(text, source=str(path)), text
