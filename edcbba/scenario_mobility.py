"""The agents' mobility section of a scenario (`world.agents.mobility`)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from edcbba.scenario_types import Float, NonNegativeFloat, PositiveFloat, Strict

__all__ = ["MOBILITY_KEYS", "MobilityConfig"]


#: Mobility model -> its keys and their defaults (`netsim.mobility`).
MOBILITY_KEYS: dict[str, dict[str, float | None]] = {
    "static": {},
    "follow_plan": {},
    "random_waypoint": {"speed_min_mps": 0.5, "speed_max_mps": 2.0, "pause_s": 0.0},
    "gauss_markov": {
        "mean_speed_mps": 1.0,
        "speed_sigma_mps": 0.2,
        "heading_sigma_rad": 0.3,
        "alpha": 0.85,
        "step_s": 1.0,
    },
    "trace": {"samples": None},
}


class MobilityConfig(Strict):
    """How the agents move while they allocate (`netsim.mobility`); static by default.

    ``follow_plan`` (mission mode only, and its default): each agent flies to the first
    task of its path at its speed and serves it (`edcbba.mission`).
    ``random_waypoint`` (speed_min_mps, speed_max_mps, pause_s), ``gauss_markov``
    (mean_speed_mps, speed_sigma_mps, heading_sigma_rad, alpha, step_s) or ``trace``
    (samples: ``[t_s, agent, x, y]`` rows, linear in between; a scenario may give
    ``file:`` a CSV of them instead). A key the chosen model does not read is an error.
    """

    model: Literal["static", "follow_plan", "random_waypoint", "gauss_markov", "trace"] = "static"
    speed_min_mps: PositiveFloat | None = None
    speed_max_mps: PositiveFloat | None = None
    pause_s: NonNegativeFloat | None = None
    mean_speed_mps: NonNegativeFloat | None = None
    speed_sigma_mps: NonNegativeFloat | None = None
    heading_sigma_rad: NonNegativeFloat | None = None
    alpha: Annotated[Float, Field(ge=0, le=1)] | None = None
    step_s: PositiveFloat | None = None
    samples: (
        Annotated[list[tuple[NonNegativeFloat, int, Float, Float]], Field(max_length=10**6)]
        | None
    ) = None

    @model_validator(mode="after")
    def _keys_of_the_model(self) -> MobilityConfig:
        read = MOBILITY_KEYS[self.model]
        for key in type(self).model_fields:
            if key != "model" and getattr(self, key) is not None and key not in read:
                allowed = ", ".join(read) or "no other key"
                raise ValueError(
                    f"{key} = {getattr(self, key)!r:.60} is not read by mobility model "
                    f"{self.model!r}; it reads: {allowed}"
                )
        params = self.params()
        if self.model == "random_waypoint" and params["speed_min_mps"] > params["speed_max_mps"]:
            raise ValueError(
                f"speed_min_mps = {params['speed_min_mps']} must be <= speed_max_mps = "
                f"{params['speed_max_mps']}"
            )
        if self.model == "trace" and not self.samples:
            raise ValueError("mobility model 'trace' needs samples: a list of [t_s, agent, x, y]")
        return self

    def params(self) -> dict[str, object]:
        """The model's parameters, defaults filled in."""
        return {
            key: default if getattr(self, key) is None else getattr(self, key)
            for key, default in MOBILITY_KEYS[self.model].items()
        }
