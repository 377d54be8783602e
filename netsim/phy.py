"""Power-based physical layer: gain matrix, noise and thresholds (pure numpy, no SimPy).

Used by the ``sinr`` reception level of `netsim.medium.Medium`. Everything here is
computed once per run: mean received power between every pair of nodes (transmit power
minus path loss plus symmetric log-normal shadowing) as one ``(n, n)`` matrix in mW, so
that a frame's received power at every node is a single row, times a per-frame fading
vector where fading is on.
"""

from __future__ import annotations

import math

import numpy as np

from netsim.config import PhyConfig

__all__ = ["db_to_linear", "dbm_to_mw", "mean_rx_power_mw", "path_loss_db"]

_C_MPS = 299_792_458.0


def dbm_to_mw(power_dbm: float) -> float:
    """Return ``10 ** (power_dbm / 10)``."""
    return 10.0 ** (power_dbm / 10.0)


def db_to_linear(ratio_db: float) -> float:
    """Return ``10 ** (ratio_db / 10)``."""
    return 10.0 ** (ratio_db / 10.0)


def path_loss_db(phy: PhyConfig, distances_m: np.ndarray) -> np.ndarray:
    """Return the mean path loss in dB for an array of distances.

    Log-distance (ns-3 LogDistancePropagationLossModel):
    ``L0 + 10 n log10(d / d0)``; Friis (ns-3 FriisPropagationLossModel):
    ``20 log10(4 pi d / lambda) + 10 log10(system_loss)``. Distances below the
    reference distance are clamped to it in both models.
    """
    d = np.maximum(np.asarray(distances_m, dtype=float), phy.reference_distance_m)
    if phy.path_loss == "log_distance":
        return phy.reference_loss_db + 10.0 * phy.exponent * np.log10(
            d / phy.reference_distance_m
        )
    wavelength_m = _C_MPS / phy.frequency_hz
    return 20.0 * np.log10(4.0 * math.pi * d / wavelength_m) + 10.0 * math.log10(phy.system_loss)


def mean_rx_power_mw(
    phy: PhyConfig, distances_m: np.ndarray, shadow_rng: np.random.Generator
) -> np.ndarray:
    """Return the ``(n, n)`` matrix of mean received powers in mW, zero on the diagonal.

    Shadowing, if ``shadowing_sigma_db > 0``, is one normal draw per unordered pair
    from `shadow_rng` (upper triangle in row-major order), the same in both
    directions and fixed for the run.
    """
    n = distances_m.shape[0]
    gain_db = -path_loss_db(phy, distances_m)
    if phy.shadowing_sigma_db > 0.0:
        z = np.triu(shadow_rng.normal(0.0, phy.shadowing_sigma_db, size=(n, n)), k=1)
        gain_db = gain_db + z + z.T
    power_mw = 10.0 ** ((phy.tx_power_dbm + gain_db) / 10.0)
    np.fill_diagonal(power_mw, 0.0)
    power_mw.flags.writeable = False
    return power_mw
