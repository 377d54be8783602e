"""Typed, validated configuration of the radio channel.

Each component is given only its own slice of the scenario: the medium receives a
`ChannelConfig`, which holds a `LossConfig`. Both are frozen dataclasses whose
`__post_init__` rejects a bad value with a `ValueError` naming the field, the value
and the allowed range, so a mistake surfaces at construction rather than mid-run.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

__all__ = ["LOSS_MODELS", "ChannelConfig", "LossConfig"]

LOSS_MODELS: tuple[str, ...] = ("none", "bernoulli", "gilbert_elliott")
"""Names accepted by `LossConfig.model`."""


def _check_range(
    name: str,
    value: float,
    low: float,
    high: float,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> None:
    """Raise `ValueError` unless `low <= value <= high` (with the given open ends).

    NaN fails every comparison, so it is rejected too.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}={value!r} must be a real number")
    above_low = value > low if low_open else value >= low
    below_high = value < high if high_open else value <= high
    if not (above_low and below_high):
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        raise ValueError(
            f"{name}={value!r} is outside the allowed range {left}{low}, {high}{right}"
        )


@dataclass(frozen=True)
class LossConfig:
    """Per-link packet-loss model, applied to every in-range receiver of a frame.

    Attributes:
        model: ``"none"`` (lossless), ``"bernoulli"`` (independent loss with
            probability `p`) or ``"gilbert_elliott"`` (two-state Markov chain per
            directed link).
        p: Bernoulli loss probability, in [0, 1).
        p_good_to_bad: Gilbert-Elliott probability, per packet on a link, of moving
            from the good to the bad state, in [0, 1].
        p_bad_to_good: Gilbert-Elliott probability, per packet on a link, of moving
            from the bad to the good state, in (0, 1]; zero would make the bad state
            absorbing and the stationary distribution undefined.
        loss_good: Loss probability in the good state, in [0, 1].
        loss_bad: Loss probability in the bad state, in [0, 1].
    """

    model: str = "none"
    p: float = 0.0
    p_good_to_bad: float = 0.0
    p_bad_to_good: float = 1.0
    loss_good: float = 0.0
    loss_bad: float = 1.0

    def __post_init__(self) -> None:
        if self.model not in LOSS_MODELS:
            raise ValueError(
                f"model={self.model!r} is not a known loss model; allowed: {', '.join(LOSS_MODELS)}"
            )
        # Every field is checked whatever the model, so a typo in an unused
        # parameter cannot lie dormant until someone switches models.
        _check_range("p", self.p, 0.0, 1.0, high_open=True)
        _check_range("p_good_to_bad", self.p_good_to_bad, 0.0, 1.0)
        _check_range("p_bad_to_good", self.p_bad_to_good, 0.0, 1.0, low_open=True)
        _check_range("loss_good", self.loss_good, 0.0, 1.0)
        _check_range("loss_bad", self.loss_bad, 0.0, 1.0)

    def stationary_bad(self) -> float:
        """Return the Gilbert-Elliott stationary probability of the bad state.

        Returns:
            ``p_good_to_bad / (p_good_to_bad + p_bad_to_good)``.
        """
        return self.p_good_to_bad / (self.p_good_to_bad + self.p_bad_to_good)

    def mean_loss(self) -> float:
        """Return the long-run fraction of link-packets lost.

        Returns:
            0 for ``"none"``; `p` for ``"bernoulli"``; for ``"gilbert_elliott"``
            ``pi_b * loss_bad + (1 - pi_b) * loss_good`` with
            ``pi_b = p_good_to_bad / (p_good_to_bad + p_bad_to_good)``.
        """
        if self.model == "none":
            return 0.0
        if self.model == "bernoulli":
            return float(self.p)
        pi_bad = self.stationary_bad()
        return pi_bad * self.loss_bad + (1.0 - pi_bad) * self.loss_good


@dataclass(frozen=True)
class ChannelConfig:
    """Unit-disk radio channel shared by all nodes.

    Attributes:
        range_m: Communication range; a receiver at distance ``<= range_m`` hears
            the frame. Must be > 0 (``math.inf`` gives a fully connected network).
        bitrate_bps: PHY bit rate, > 0 and finite.
        preamble_s: Fixed per-frame overhead added to the airtime, >= 0 and finite.
        propagation_speed_mps: Signal speed, > 0 (``math.inf`` removes
            propagation delay).
        loss: Per-link loss model.
    """

    range_m: float = 10.0
    bitrate_bps: float = 250_000.0
    preamble_s: float = 0.0
    propagation_speed_mps: float = 299_792_458.0
    loss: LossConfig = field(default_factory=LossConfig)

    def __post_init__(self) -> None:
        _check_range("range_m", self.range_m, 0.0, math.inf, low_open=True)
        _check_range("bitrate_bps", self.bitrate_bps, 0.0, math.inf, low_open=True, high_open=True)
        _check_range("preamble_s", self.preamble_s, 0.0, math.inf, high_open=True)
        _check_range(
            "propagation_speed_mps", self.propagation_speed_mps, 0.0, math.inf, low_open=True
        )
        if not isinstance(self.loss, LossConfig):
            raise ValueError(f"loss={self.loss!r} must be a LossConfig")
