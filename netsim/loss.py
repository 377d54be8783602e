"""Per-link packet loss: none, Bernoulli, Gilbert-Elliott (pure numpy, no SimPy).

The draws are fixed per frame: sender ``a`` draws a vector of ``n_nodes`` uniforms
indexed by receiver id from its own stream for the loss decision and, for
Gilbert-Elliott only, a second such vector for the state step, whether or not those
receivers are in range. So the m-th frame of sender ``a`` sees the same draws whatever
any other node did (common random numbers across protocols).

Models are registered by name in `LOSSES`; `LOSS_MODELS` is the tuple of names the
configuration accepts.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from netsim.radio import LOSS

if TYPE_CHECKING:
    from collections.abc import Sequence

    from netsim.config import LossConfig

__all__ = [
    "LOSSES",
    "LOSS_MODELS",
    "Bernoulli",
    "GilbertElliott",
    "LossModel",
    "NoLoss",
    "gilbert_elliott_from_means",
]

#: The Gilbert-Elliott chain's own keys, which ``mean_loss`` and ``mean_burst`` replace.
_CHAIN_KEYS = ("p_good_to_bad", "p_bad_to_good", "loss_good", "loss_bad")


def gilbert_elliott_from_means(section: dict[str, object]) -> dict[str, object]:
    """A ``loss:`` mapping with ``mean_loss`` and ``mean_burst`` turned into the chain's keys.

    ``mean_burst`` is the mean length, in packets, of a run of losses: with loss 0 in
    the good state and 1 in the bad one, ``p_bad_to_good = 1 / mean_burst`` and
    ``p_good_to_bad = mean_loss p_bad_to_good / (1 - mean_loss)``, so the stationary
    loss is ``mean_loss``. A mapping without either key is returned as it is.

    Raises:
        ValueError: one key without the other, a model other than gilbert_elliott, the
            chain's keys given too, or values out of range (naming the key).
    """
    if "mean_loss" not in section and "mean_burst" not in section:
        return section
    prefix = "channel.loss."
    missing = [k for k in ("mean_loss", "mean_burst") if k not in section]
    if missing:
        raise ValueError(f"{prefix}{missing[0]} is missing: give mean_loss and mean_burst together")
    if section.get("model") != "gilbert_elliott":
        raise ValueError(f"{prefix}mean_loss and mean_burst need model gilbert_elliott")
    clash = [k for k in _CHAIN_KEYS if k in section]
    if clash:
        raise ValueError(f"{prefix}{clash[0]} cannot be given with mean_loss and mean_burst")
    mean_loss, mean_burst = section["mean_loss"], section["mean_burst"]
    if (
        isinstance(mean_loss, bool)
        or not isinstance(mean_loss, (int, float))
        or not (0.0 <= mean_loss < 1.0)
    ):
        raise ValueError(f"{prefix}mean_loss={mean_loss!r:.80} must be a number in [0, 1)")
    if (
        isinstance(mean_burst, bool)
        or not isinstance(mean_burst, (int, float))
        or not (1.0 <= mean_burst < float("inf"))
    ):
        raise ValueError(f"{prefix}mean_burst={mean_burst!r:.80} must be a number >= 1 (packets)")
    p_bad_to_good = 1.0 / mean_burst
    p_good_to_bad = mean_loss * p_bad_to_good / (1.0 - mean_loss)
    if p_good_to_bad > 1.0:
        raise ValueError(
            f"{prefix}mean_loss={mean_loss!r} with mean_burst={mean_burst!r} needs "
            f"p_good_to_bad = {p_good_to_bad:.3g} > 1: give longer bursts"
        )
    rest = {k: v for k, v in section.items() if k not in ("mean_loss", "mean_burst")}
    chain = {"p_good_to_bad": p_good_to_bad, "p_bad_to_good": p_bad_to_good}
    return {**rest, **chain, "loss_good": 0.0, "loss_bad": 1.0}


class LossModel:
    """Base of the loss models: draws one frame's outcomes at every node.

    Every frame is drawn at its start, ``start_s`` (simulated seconds, never
    decreasing for one sender).

    Args:
        config: The loss parameters.
        sender_rngs: One stream per sender (node ``a`` draws from ``sender_rngs[a]``).
        state_rng: Stream of the initial link states (Gilbert-Elliott only).
        neighbours: Per sender, the receivers in range (read-only index arrays).
    """

    def __init__(
        self,
        config: LossConfig,
        sender_rngs: Sequence[np.random.Generator],
        state_rng: np.random.Generator,
        neighbours: Sequence[np.ndarray],
    ) -> None:
        self.config = config
        self._rngs = sender_rngs
        self._neighbours = neighbours
        self._n = len(neighbours)

    def kept(self, sender: int, start_s: float) -> np.ndarray:
        """Draw one frame of `sender` starting at `start_s`; return the kept mask over all nodes.

        True = kept.
        """
        raise NotImplementedError

    def surviving(self, sender: int, receivers: np.ndarray, start_s: float) -> np.ndarray:
        """Draw one frame of `sender` starting at `start_s`; return the `receivers` that keep it."""
        return receivers[self.kept(sender, start_s)[receivers]]

    def drop(self, kept: np.ndarray, ok: np.ndarray, status: np.ndarray) -> None:
        """Apply a frame's `kept` mask: mark receivers in `ok` it loses as `LOSS`, in place."""
        lost = ok & ~kept
        status[lost] = LOSS
        ok &= kept


class NoLoss(LossModel):
    """Lossless: draws nothing, keeps every frame."""

    def __init__(
        self,
        config: LossConfig,
        sender_rngs: Sequence[np.random.Generator],
        state_rng: np.random.Generator,
        neighbours: Sequence[np.ndarray],
    ) -> None:
        super().__init__(config, sender_rngs, state_rng, neighbours)
        self._all = np.ones(self._n, dtype=bool)
        self._all.flags.writeable = False

    def kept(self, sender: int, start_s: float) -> np.ndarray:
        """Return an all-True mask (no draw)."""
        return self._all

    def surviving(self, sender: int, receivers: np.ndarray, start_s: float) -> np.ndarray:
        """Return `receivers` unchanged (no draw)."""
        return receivers

    def drop(self, kept: np.ndarray, ok: np.ndarray, status: np.ndarray) -> None:
        """Do nothing: no frame is lost."""


class Bernoulli(LossModel):
    """Independent loss with probability ``p`` per link and frame."""

    def kept(self, sender: int, start_s: float) -> np.ndarray:
        """Draw ``n_nodes`` uniforms; receiver ``b`` keeps the frame iff ``u[b] >= p``."""
        return self._rngs[sender].random(self._n) >= self.config.p


class GilbertElliott(LossModel):
    """Two-state Markov chain per directed link (good / bad), each with its loss rate.

    Every directed link starts in the stationary distribution (one ``(n, n)`` draw
    from `state_rng`), so the loss rate has no warm-up transient.
    """

    def __init__(
        self,
        config: LossConfig,
        sender_rngs: Sequence[np.random.Generator],
        state_rng: np.random.Generator,
        neighbours: Sequence[np.ndarray],
    ) -> None:
        super().__init__(config, sender_rngs, state_rng, neighbours)
        n = self._n
        self.link_bad = state_rng.random((n, n)) < config.stationary_bad()

    def kept(self, sender: int, start_s: float) -> np.ndarray:
        """Decide loss with each link's current state, then step the in-range links.

        Only links this frame actually crosses (the in-range ones) advance, so a
        link's chain is indexed by its own packets.
        """
        loss = self.config
        rng = self._rngs[sender]
        n = self._n
        u_loss = rng.random(n)
        u_step = rng.random(n)
        bad = self.link_bad[sender]
        kept = u_loss >= np.where(bad, loss.loss_bad, loss.loss_good)
        neighbours = self._neighbours[sender]
        u = u_step[neighbours]
        b = bad[neighbours]
        self.link_bad[sender, neighbours] = np.where(
            b, u >= loss.p_bad_to_good, u < loss.p_good_to_bad
        )
        return kept


LOSSES: dict[str, type[LossModel]] = {
    "none": NoLoss,
    "bernoulli": Bernoulli,
    "gilbert_elliott": GilbertElliott,
}
"""Loss models by name."""

LOSS_MODELS: tuple[str, ...] = tuple(LOSSES)
"""Names accepted by `LossConfig.model`."""
