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

__all__ = ["LOSSES", "LOSS_MODELS", "Bernoulli", "GilbertElliott", "LossModel", "NoLoss"]


class LossModel:
    """Base of the loss models: draws one frame's outcomes at every node.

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

    def kept(self, sender: int) -> np.ndarray:
        """Draw one frame of `sender` and return the kept mask over all nodes (True = kept)."""
        raise NotImplementedError

    def surviving(self, sender: int, receivers: np.ndarray) -> np.ndarray:
        """Draw one frame of `sender` and return those of `receivers` that keep it."""
        return receivers[self.kept(sender)[receivers]]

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

    def kept(self, sender: int) -> np.ndarray:
        """Return an all-True mask (no draw)."""
        return self._all

    def surviving(self, sender: int, receivers: np.ndarray) -> np.ndarray:
        """Return `receivers` unchanged (no draw)."""
        return receivers

    def drop(self, kept: np.ndarray, ok: np.ndarray, status: np.ndarray) -> None:
        """Do nothing: no frame is lost."""


class Bernoulli(LossModel):
    """Independent loss with probability ``p`` per link and frame."""

    def kept(self, sender: int) -> np.ndarray:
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

    def kept(self, sender: int) -> np.ndarray:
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
