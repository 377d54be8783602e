"""Typed, validated configuration of the radio channel.

Each component is given only its own slice of the scenario: the medium receives a
`ChannelConfig`, which holds a `LossConfig`. Both are frozen dataclasses whose
`__post_init__` rejects a bad value with a `ChannelConfigError` (a `ValueError`) naming the field, the value
and the allowed range, so a mistake surfaces at construction rather than mid-run.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, fields

__all__ = [
    "FADING_MODELS",
    "LOSS_MODELS",
    "MAC_KINDS",
    "PATH_LOSS_MODELS",
    "PRESETS",
    "RECEPTION_MODELS",
    "ChannelConfig",
    "ChannelConfigError",
    "LossConfig",
    "MacConfig",
    "PhyConfig",
    "channel_config_from_mapping",
]

LOSS_MODELS: tuple[str, ...] = ("none", "bernoulli", "gilbert_elliott")
"""Names accepted by `LossConfig.model`."""

RECEPTION_MODELS: tuple[str, ...] = ("ideal", "unit_disk", "sinr")
"""Names accepted by `ChannelConfig.reception`."""

MAC_KINDS: tuple[str, ...] = ("none", "jitter", "csma", "csma_802154")
"""Names accepted by `MacConfig.kind`."""

PATH_LOSS_MODELS: tuple[str, ...] = ("log_distance", "friis")
"""Names accepted by `PhyConfig.path_loss`."""

FADING_MODELS: tuple[str, ...] = ("none", "rayleigh", "nakagami")
"""Names accepted by `PhyConfig.fading`."""


class ChannelConfigError(ValueError):
    """A channel setting is invalid; the message names the key, the value and what is allowed."""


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
        raise ChannelConfigError(f"{name}={value!r} must be a real number")
    above_low = value > low if low_open else value >= low
    below_high = value < high if high_open else value <= high
    if not (above_low and below_high):
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        raise ChannelConfigError(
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
            raise ChannelConfigError(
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


def _check_choice(name: str, value: object, allowed: tuple[str, ...], what: str) -> None:
    if value not in allowed:
        raise ChannelConfigError(
            f"{name}={value!r} is not a known {what}; allowed: {', '.join(allowed)}"
        )


def _check_int(name: str, value: object, low: int, high: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ChannelConfigError(f"{name}={value!r} must be an integer")
    if value < low or (high is not None and value > high):
        top = "inf" if high is None else str(high)
        raise ChannelConfigError(f"{name}={value!r} is outside the allowed range [{low}, {top}]")


def _check_bool(name: str, value: object) -> None:
    if not isinstance(value, bool):
        raise ChannelConfigError(f"{name}={value!r} must be true or false")


def _check_finite(name: str, value: float) -> None:
    _check_range(name, value, -math.inf, math.inf, low_open=True, high_open=True)


@dataclass(frozen=True)
class MacConfig:
    """Medium access before each frame.

    Attributes:
        kind: ``"none"`` (send at once), ``"jitter"`` (uniform delay in
            ``[0, jitter_s]`` before a message's first frame), ``"csma"`` (802.11
            broadcast DCF: DIFS idle, then ``U{0..cw_min}`` idle slots, the counter
            frozen while the medium is busy and resumed after a new DIFS; no ACK, no
            retry, no EIFS) or ``"csma_802154"`` (802.15.4 unslotted CSMA-CA).
        jitter_s: Maximum jitter, >= 0.
        slot_s: 802.11 slot time (9 us for 802.11a/g OFDM), > 0.
        sifs_s: 802.11 SIFS (16 us); kept for completeness, broadcast uses only DIFS.
        difs_s: 802.11 DIFS = SIFS + 2 slots (34 us).
        cw_min: 802.11 minimum contention window (15): backoff is drawn from
            ``0..cw_min`` slots. Broadcast never doubles it.
        backoff_unit_s: 802.15.4 aUnitBackoffPeriod (20 symbols = 320 us), > 0.
        min_be: 802.15.4 macMinBE (3).
        max_be: 802.15.4 macMaxBE (5), >= min_be.
        max_backoffs: 802.15.4 macMaxCSMABackoffs (4): after a busy CCA with
            ``NB > max_backoffs`` the frame is dropped (reason ``mac_give_up``), so at
            most ``max_backoffs + 1`` CCAs are made.
        cca_s: 802.15.4 CCA duration (8 symbols = 128 us): the channel is busy if a
            detectable signal is present at any time in the window.
        turnaround_s: Rx-to-Tx turnaround after a clear CCA (802.15.4: 12 symbols =
            192 us), >= 0.
    """

    kind: str = "none"
    jitter_s: float = 0.01
    slot_s: float = 9e-6
    sifs_s: float = 16e-6
    difs_s: float = 34e-6
    cw_min: int = 15
    backoff_unit_s: float = 320e-6
    min_be: int = 3
    max_be: int = 5
    max_backoffs: int = 4
    cca_s: float = 128e-6
    turnaround_s: float = 0.0

    def __post_init__(self) -> None:
        _check_choice("kind", self.kind, MAC_KINDS, "MAC")
        _check_range("jitter_s", self.jitter_s, 0.0, math.inf, high_open=True)
        _check_range("slot_s", self.slot_s, 0.0, math.inf, low_open=True, high_open=True)
        _check_range("sifs_s", self.sifs_s, 0.0, math.inf, high_open=True)
        _check_range("difs_s", self.difs_s, 0.0, math.inf, high_open=True)
        _check_int("cw_min", self.cw_min, 0, 1 << 20)
        _check_range(
            "backoff_unit_s", self.backoff_unit_s, 0.0, math.inf, low_open=True, high_open=True
        )
        _check_int("min_be", self.min_be, 0, 30)
        _check_int("max_be", self.max_be, 0, 30)
        if self.max_be < self.min_be:
            raise ChannelConfigError(
                f"max_be={self.max_be!r} must be >= min_be={self.min_be!r}"
            )
        _check_int("max_backoffs", self.max_backoffs, 0, 1000)
        _check_range("cca_s", self.cca_s, 0.0, math.inf, high_open=True)
        _check_range("turnaround_s", self.turnaround_s, 0.0, math.inf, high_open=True)


@dataclass(frozen=True)
class PhyConfig:
    """Power-based physical layer, used when ``ChannelConfig.reception == "sinr"``.

    Defaults are ns-3's Wi-Fi defaults (YansWifiChannelHelper::Default, wifi-phy.cc).

    Attributes:
        tx_power_dbm: Transmit power (ns-3: 16.0206 dBm), finite.
        path_loss: ``"log_distance"``: ``L(d) = reference_loss_db + 10 exponent
            log10(d / reference_distance_m)``; or ``"friis"``: ``L(d) = 20 log10(4 pi d
            / lambda) + 10 log10(system_loss)``. For both, distances below
            `reference_distance_m` are clamped to it.
        exponent: Log-distance exponent (3), > 0.
        reference_loss_db: Log-distance loss at the reference distance (46.6777 dB,
            Friis at 5.15 GHz and 1 m), finite.
        reference_distance_m: > 0 (1 m).
        frequency_hz: Carrier frequency for Friis (5.15 GHz), > 0.
        system_loss: Friis system loss, linear, >= 1 (1 = none).
        noise_figure_db: Receiver noise figure (7 dB), >= 0. Noise power is
            ``-174 dBm/Hz + 10 log10(bandwidth_hz) + noise_figure_db``.
        bandwidth_hz: Receiver bandwidth (20 MHz), > 0.
        sensitivity_dbm: A frame whose received power is below this is not received
            (reason ``sensitivity``, or ``range`` if even its mean power is below);
            its energy still adds to interference. Finite.
        preamble_detection_dbm: Optional (``None`` = off) minimum received power for
            the preamble to be detected (ns-3 ThresholdPreambleDetectionModel: -82 dBm).
        preamble_detection_snr_db: Minimum SINR at the start of the frame for the
            preamble to be detected (4 dB), used only with `preamble_detection_dbm`.
        cca_threshold_dbm: Carrier sense: the medium is busy at a node while a signal
            received there at or above this power is on the air (ns-3 CCA
            sensitivity -82 dBm). Finite.
        sinr_threshold_db: A locked frame is received iff its minimum SINR over the
            frame is ``>=`` this (dB). Finite.
        shadowing_sigma_db: Log-normal shadowing standard deviation (0 = off), per
            link, symmetric, fixed for the run; >= 0.
        fading: ``"none"``, ``"rayleigh"`` or ``"nakagami"``: a power gain drawn per
            frame per receiver (exponential of mean 1; Gamma(m, 1/m)).
        nakagami_m: Nakagami shape m, >= 0.5 (m = 1 is Rayleigh).
    """

    tx_power_dbm: float = 16.0206
    path_loss: str = "log_distance"
    exponent: float = 3.0
    reference_loss_db: float = 46.6777
    reference_distance_m: float = 1.0
    frequency_hz: float = 5.15e9
    system_loss: float = 1.0
    noise_figure_db: float = 7.0
    bandwidth_hz: float = 20e6
    sensitivity_dbm: float = -101.0
    preamble_detection_dbm: float | None = None
    preamble_detection_snr_db: float = 4.0
    cca_threshold_dbm: float = -82.0
    sinr_threshold_db: float = 4.0
    shadowing_sigma_db: float = 0.0
    fading: str = "none"
    nakagami_m: float = 1.0

    def __post_init__(self) -> None:
        _check_finite("tx_power_dbm", self.tx_power_dbm)
        _check_choice("path_loss", self.path_loss, PATH_LOSS_MODELS, "path-loss model")
        _check_range("exponent", self.exponent, 0.0, math.inf, low_open=True, high_open=True)
        _check_finite("reference_loss_db", self.reference_loss_db)
        _check_range(
            "reference_distance_m",
            self.reference_distance_m,
            0.0,
            math.inf,
            low_open=True,
            high_open=True,
        )
        _check_range(
            "frequency_hz", self.frequency_hz, 0.0, math.inf, low_open=True, high_open=True
        )
        _check_range("system_loss", self.system_loss, 1.0, math.inf, high_open=True)
        _check_range("noise_figure_db", self.noise_figure_db, 0.0, math.inf, high_open=True)
        _check_range(
            "bandwidth_hz", self.bandwidth_hz, 0.0, math.inf, low_open=True, high_open=True
        )
        _check_finite("sensitivity_dbm", self.sensitivity_dbm)
        if self.preamble_detection_dbm is not None:
            _check_finite("preamble_detection_dbm", self.preamble_detection_dbm)
        _check_finite("preamble_detection_snr_db", self.preamble_detection_snr_db)
        _check_finite("cca_threshold_dbm", self.cca_threshold_dbm)
        _check_finite("sinr_threshold_db", self.sinr_threshold_db)
        _check_range(
            "shadowing_sigma_db", self.shadowing_sigma_db, 0.0, math.inf, high_open=True
        )
        _check_choice("fading", self.fading, FADING_MODELS, "fading model")
        _check_range("nakagami_m", self.nakagami_m, 0.5, math.inf, high_open=True)

    def noise_dbm(self) -> float:
        """Return thermal noise power: ``-174 + 10 log10(bandwidth_hz) + noise_figure_db``."""
        return -174.0 + 10.0 * math.log10(self.bandwidth_hz) + self.noise_figure_db

    def path_loss_db(self, distance_m: float) -> float:
        """Return the mean path loss in dB at `distance_m` (no shadowing, no fading)."""
        d = max(float(distance_m), self.reference_distance_m)
        if self.path_loss == "log_distance":
            return self.reference_loss_db + 10.0 * self.exponent * math.log10(
                d / self.reference_distance_m
            )
        wavelength_m = 299_792_458.0 / self.frequency_hz
        return 20.0 * math.log10(4.0 * math.pi * d / wavelength_m) + 10.0 * math.log10(
            self.system_loss
        )


@dataclass(frozen=True)
class ChannelConfig:
    """Radio channel shared by all nodes: one configuration for every level.

    The default (``reception="ideal"``, ``mac.kind="none"``, no fragmentation) is the
    ideal / lossy unit-disk level: every in-range node receives every frame unless the
    loss model drops it.

    Attributes:
        range_m: Communication range; at the ``ideal`` and ``unit_disk`` levels a
            receiver at distance ``<= range_m`` can receive the frame. Must be > 0
            (``math.inf`` gives a fully connected network). Unused for reception at the
            ``sinr`` level, where received power decides.
        bitrate_bps: PHY bit rate, > 0 and finite.
        preamble_s: Fixed per-frame overhead added to the airtime, >= 0 and finite.
        propagation_speed_mps: Signal speed, > 0 (``math.inf`` removes
            propagation delay).
        loss: Per-link loss model, applied on top of every other cause.
        interference_range_m: ``unit_disk``: a signal interferes within this range;
            ``None`` means `range_m`; must be >= `range_m`.
        detection_range_m: ``unit_disk``: carrier sense is busy within this range;
            ``None`` means the interference range; must be >= `range_m` (a node that
            can decode a frame can also sense it).
        header_bytes: MAC/PHY overhead bytes added to every frame (fragment), >= 0.
        max_frame_bytes: Largest frame including `header_bytes`; larger messages are
            fragmented into frames sent back to back, and a message is lost at a
            receiver if any fragment is. ``None`` = no limit. Must exceed
            `header_bytes`.
        symbol_s: OFDM symbol time; if > 0 the data part of the airtime is rounded up
            to whole symbols of ``bitrate_bps * symbol_s`` bits (802.11a: 4 us).
        phy_overhead_bits: Bits added to the data part of each frame (802.11a OFDM:
            16 SERVICE + 6 tail = 22), >= 0.
        reception: ``"ideal"`` (no collisions), ``"unit_disk"`` (INET semantics:
            any overlap at a receiver destroys both frames) or ``"sinr"``.
        half_duplex: At ``unit_disk``/``sinr``: a transmitting node cannot receive.
        mac: Medium access.
        phy: Power, path loss, noise, thresholds, shadowing and fading (``sinr`` only).
    """

    range_m: float = 10.0
    bitrate_bps: float = 250_000.0
    preamble_s: float = 0.0
    propagation_speed_mps: float = 299_792_458.0
    loss: LossConfig = field(default_factory=LossConfig)
    interference_range_m: float | None = None
    detection_range_m: float | None = None
    header_bytes: int = 0
    max_frame_bytes: int | None = None
    symbol_s: float = 0.0
    phy_overhead_bits: int = 0
    reception: str = "ideal"
    half_duplex: bool = True
    mac: MacConfig = field(default_factory=MacConfig)
    phy: PhyConfig = field(default_factory=PhyConfig)

    def __post_init__(self) -> None:
        _check_range("range_m", self.range_m, 0.0, math.inf, low_open=True)
        _check_range("bitrate_bps", self.bitrate_bps, 0.0, math.inf, low_open=True, high_open=True)
        _check_range("preamble_s", self.preamble_s, 0.0, math.inf, high_open=True)
        _check_range(
            "propagation_speed_mps", self.propagation_speed_mps, 0.0, math.inf, low_open=True
        )
        if not isinstance(self.loss, LossConfig):
            raise ChannelConfigError(f"loss={self.loss!r} must be a LossConfig")
        if self.interference_range_m is not None:
            _check_range("interference_range_m", self.interference_range_m, 0.0, math.inf)
            if self.interference_range_m < self.range_m:
                raise ChannelConfigError(
                    f"interference_range_m={self.interference_range_m!r} must be >= "
                    f"range_m={self.range_m!r}"
                )
        if self.detection_range_m is not None:
            _check_range("detection_range_m", self.detection_range_m, 0.0, math.inf)
            if self.detection_range_m < self.range_m:
                raise ChannelConfigError(
                    f"detection_range_m={self.detection_range_m!r} must be >= "
                    f"range_m={self.range_m!r} (a node that can decode a frame can sense it)"
                )
        _check_int("header_bytes", self.header_bytes, 0)
        if self.max_frame_bytes is not None:
            _check_int("max_frame_bytes", self.max_frame_bytes, 1)
            if self.max_frame_bytes <= self.header_bytes:
                raise ChannelConfigError(
                    f"max_frame_bytes={self.max_frame_bytes!r} must be > "
                    f"header_bytes={self.header_bytes!r}"
                )
        _check_range("symbol_s", self.symbol_s, 0.0, math.inf, high_open=True)
        _check_int("phy_overhead_bits", self.phy_overhead_bits, 0)
        _check_choice("reception", self.reception, RECEPTION_MODELS, "reception model")
        _check_bool("half_duplex", self.half_duplex)
        if not isinstance(self.mac, MacConfig):
            raise ChannelConfigError(f"mac={self.mac!r} must be a MacConfig")
        if not isinstance(self.phy, PhyConfig):
            raise ChannelConfigError(f"phy={self.phy!r} must be a PhyConfig")

    @property
    def effective_interference_range_m(self) -> float:
        """`interference_range_m`, or `range_m` when it is ``None``."""
        if self.interference_range_m is None:
            return self.range_m
        return self.interference_range_m

    @property
    def effective_detection_range_m(self) -> float:
        """`detection_range_m`, or the interference range when it is ``None``."""
        if self.detection_range_m is None:
            return self.effective_interference_range_m
        return self.detection_range_m

    def is_default_level(self) -> bool:
        """True for the ideal/lossy level (ideal reception, no MAC, no fragmentation).

        At this level the medium keeps its original, contention-free code path and
        draws nothing beyond the loss model's per-sender streams.
        """
        return self.reception == "ideal" and self.mac.kind == "none" and self.max_frame_bytes is None

    def frame_airtime_s(self, frame_bytes: int) -> float:
        """Return the airtime of one frame of `frame_bytes` bytes (header included).

        ``preamble_s + (phy_overhead_bits + 8 frame_bytes) / bitrate_bps``, the data
        part rounded up to whole symbols when `symbol_s` > 0.
        """
        if self.symbol_s > 0.0:
            bits_per_symbol = self.bitrate_bps * self.symbol_s
            n_symbols = math.ceil((self.phy_overhead_bits + 8 * frame_bytes) / bits_per_symbol - 1e-9)
            return self.preamble_s + n_symbols * self.symbol_s
        if self.phy_overhead_bits:
            return self.preamble_s + (self.phy_overhead_bits + 8.0 * frame_bytes) / self.bitrate_bps
        # Kept as the original expression so default-level airtimes are bit-identical.
        return self.preamble_s + 8.0 * frame_bytes / self.bitrate_bps

    def fragment_sizes(self, size_bytes: int) -> list[int]:
        """Return the on-air frame sizes (header included) a message of `size_bytes` becomes."""
        header = self.header_bytes
        if self.max_frame_bytes is None:
            return [size_bytes + header]
        per_frame = self.max_frame_bytes - header
        if size_bytes <= per_frame:
            return [size_bytes + header]
        full, rest = divmod(size_bytes, per_frame)
        sizes = [self.max_frame_bytes] * full
        if rest:
            sizes.append(rest + header)
        return sizes


# Presets ------------------------------------------------------------------------

PRESETS: dict[str, dict[str, object]] = {
    # 802.11a/g/p broadcast at the lowest basic rate, 6 Mbps OFDM, on ns-3's default
    # Wi-Fi channel. Airtime = 20 us + ceil((16 + 6 + 8 bytes) / 24) * 4 us; 36 bytes
    # of MAC header (24) + LLC/SNAP (8) + FCS (4): 100 B payload -> 136 B -> 208 us.
    # range_m is the -82 dBm preamble-detection distance (51.46 m), used only if the
    # reception level is switched to unit_disk.
    "wifi-6mbps": {
        "range_m": 51.46,
        "bitrate_bps": 6e6,
        "preamble_s": 20e-6,
        "symbol_s": 4e-6,
        "phy_overhead_bits": 22,
        "header_bytes": 36,
        "reception": "sinr",
        "mac": {"kind": "csma", "slot_s": 9e-6, "sifs_s": 16e-6, "difs_s": 34e-6, "cw_min": 15},
        "phy": {
            "tx_power_dbm": 16.0206,
            "path_loss": "log_distance",
            "exponent": 3.0,
            "reference_loss_db": 46.6777,
            "reference_distance_m": 1.0,
            "frequency_hz": 5.15e9,
            "noise_figure_db": 7.0,
            "bandwidth_hz": 20e6,
            "sensitivity_dbm": -101.0,
            "preamble_detection_dbm": -82.0,
            "preamble_detection_snr_db": 4.0,
            "cca_threshold_dbm": -82.0,
            "sinr_threshold_db": 4.0,
        },
    },
    # IEEE 802.15.4 O-QPSK at 2.4 GHz: 250 kbps; 6-byte PHY header (4 preamble + SFD +
    # PHR) = 192 us; 11 bytes of MAC header + FCS per frame; PSDU <= 127 bytes, so a
    # 160-byte message needs 2 frames. Unslotted CSMA-CA. Radio figures of a CC2420-
    # class transceiver: 0 dBm, sensitivity -95 dBm, CCA -77 dBm, NF 10 dB over 2 MHz;
    # SINR threshold 2 dB (approximate DSSS O-QPSK 1% PER point). Reference loss
    # 40.05 dB = Friis at 2.4 GHz and 1 m; exponent 3 -> about 68 m range.
    "802.15.4": {
        "range_m": 68.0,
        "bitrate_bps": 250_000.0,
        "preamble_s": 192e-6,
        "symbol_s": 0.0,
        "phy_overhead_bits": 0,
        "header_bytes": 11,
        "max_frame_bytes": 127,
        "reception": "sinr",
        "mac": {
            "kind": "csma_802154",
            "backoff_unit_s": 320e-6,
            "min_be": 3,
            "max_be": 5,
            "max_backoffs": 4,
            "cca_s": 128e-6,
            "turnaround_s": 192e-6,
        },
        "phy": {
            "tx_power_dbm": 0.0,
            "path_loss": "log_distance",
            "exponent": 3.0,
            "reference_loss_db": 40.05,
            "reference_distance_m": 1.0,
            "frequency_hz": 2.4e9,
            "noise_figure_db": 10.0,
            "bandwidth_hz": 2e6,
            "sensitivity_dbm": -95.0,
            "preamble_detection_dbm": None,
            "cca_threshold_dbm": -77.0,
            "sinr_threshold_db": 2.0,
        },
    },
    # LoRa SF7, BW 125 kHz, CR 4/5 at 868 MHz: bit rate 7 * 125e3 / 2^7 * 4/5 =
    # 5468.75 bps; symbol 1.024 ms. Airtime approximates Semtech's formula: preamble
    # 8 + 4.25 symbols plus the 8 fixed payload symbols = 20.736 ms, then 20 header +
    # 16 CRC bits + 8 bits per byte at 5468.75 bps (no rounding to symbols): 20 bytes
    # on air -> 56.6 ms (Semtech: 56.6 ms). 13 bytes of LoRaWAN MAC overhead per frame,
    # 255-byte PHY payload limit. 20 dBm, sensitivity -123 dBm (SX1276, SF7/125 kHz),
    # SINR threshold -7.5 dB (SF7 demodulation floor; note this makes co-SF capture
    # optimistic, Bor et al. 2016 use 6 dB), NF 6 dB. Pure ALOHA (mac none), as in
    # LoRaWAN class A: pair it with mac.kind jitter for synchronised rounds.
    # Reference loss 31.22 dB = Friis at 868 MHz and 1 m; exponent 3 -> about 5.3 km.
    "lora-sf7": {
        "range_m": 5300.0,
        "bitrate_bps": 5468.75,
        "preamble_s": 20.736e-3,
        "symbol_s": 0.0,
        "phy_overhead_bits": 36,
        "header_bytes": 13,
        "max_frame_bytes": 255,
        "reception": "sinr",
        "mac": {"kind": "none"},
        "phy": {
            "tx_power_dbm": 20.0,
            "path_loss": "log_distance",
            "exponent": 3.0,
            "reference_loss_db": 31.22,
            "reference_distance_m": 1.0,
            "frequency_hz": 868e6,
            "noise_figure_db": 6.0,
            "bandwidth_hz": 125e3,
            "sensitivity_dbm": -123.0,
            "preamble_detection_dbm": None,
            "cca_threshold_dbm": -123.0,
            "sinr_threshold_db": -7.5,
        },
    },
}
"""Named radio presets: nested defaults that explicit keys override."""

_SECTIONS: dict[str, type] = {"loss": LossConfig, "mac": MacConfig, "phy": PhyConfig}


def _merge(base: dict[str, object], override: dict[str, object]) -> dict[str, object]:
    merged = dict(base)
    for key, value in override.items():
        if key in _SECTIONS and isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}  # type: ignore[dict-item]
        else:
            merged[key] = value
    return merged


def _field_names(cls: type) -> list[str]:
    return [f.name for f in fields(cls)]


def _build(cls: type, values: dict[str, object], prefix: str, extra: dict[str, object]) -> object:
    allowed = [name for name in _field_names(cls) if name not in extra or name in _SECTIONS]
    for key in values:
        if key not in allowed:
            listed = sorted(allowed + (["preset"] if cls is ChannelConfig else []))
            raise ChannelConfigError(
                f"{prefix}{key} is not a known key; allowed: {', '.join(listed)}"
            )
    try:
        return cls(**{**values, **extra})
    except ChannelConfigError as error:
        raise ChannelConfigError(f"{prefix}{error}") from None
    except TypeError as error:  # pragma: no cover - guarded by the key check above
        raise ChannelConfigError(f"{prefix[:-1]}: {error}") from None


def channel_config_from_mapping(mapping: dict[str, object]) -> ChannelConfig:
    """Build a validated `ChannelConfig` from a plain nested dict, as YAML gives it.

    Accepts either the ``channel:`` section itself or a dict whose only key is
    ``"channel"``. If ``preset`` is given (see `PRESETS`) it fills defaults and every
    explicit key overrides it; inside ``loss``, ``mac`` and ``phy`` keys override one
    by one. ``null`` values are passed as ``None``.

    Args:
        mapping: Keys as the `ChannelConfig` fields plus ``preset``; ``loss``, ``mac``
            and ``phy`` are nested dicts of `LossConfig`, `MacConfig`, `PhyConfig`
            fields.

    Returns:
        The frozen configuration.

    Raises:
        ChannelConfigError: For an unknown key or preset, or an invalid value; the
            message names the dotted key (e.g. ``channel.mac.cw_min``), the value and
            what is allowed.
    """
    if not isinstance(mapping, dict):
        raise ChannelConfigError(f"channel={mapping!r} must be a mapping")
    if set(mapping) == {"channel"} and isinstance(mapping["channel"], dict):
        mapping = mapping["channel"]
    values = dict(mapping)
    preset = values.pop("preset", None)
    if preset is not None:
        if preset not in PRESETS:
            raise ChannelConfigError(
                f"channel.preset={preset!r} is not a known preset; allowed: {', '.join(PRESETS)}"
            )
        values = _merge(PRESETS[preset], values)
    sections: dict[str, object] = {}
    for name, cls in _SECTIONS.items():
        section = values.pop(name, None)
        if section is None:
            section = {}
        if not isinstance(section, dict):
            raise ChannelConfigError(f"channel.{name}={section!r} must be a mapping")
        sections[name] = _build(cls, section, f"channel.{name}.", {})
    return _build(ChannelConfig, values, "channel.", sections)  # type: ignore[return-value]
