"""Typed, validated configuration of the radio channel.

Each component is given only its own slice of the scenario: the medium receives a
`ChannelConfig`, which holds a `LossConfig`, a `MacConfig` and a `PhyConfig`. All are
frozen dataclasses whose `__post_init__` rejects a bad value with a
`ChannelConfigError` (a `ValueError`) naming the field, the value and the allowed
range, so a mistake surfaces at construction rather than mid-run. Model names are
checked against the tuples beside each model registry (`netsim.loss`, `netsim.mac`,
`netsim.reception`, `netsim.phy`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from netsim._checks import (
    ChannelConfigError,
    check_bool,
    check_choice,
    check_finite,
    check_int,
    check_range,
    show,
)
from netsim.error_rate import ERROR_MODELS, MODES, models_for
from netsim.loss import LOSS_MODELS, loss_from_means
from netsim.mac import MAC_KINDS
from netsim.phy import FADING_MODELS, PATH_LOSS_MODELS, SPEED_OF_LIGHT_MPS
from netsim.presets import PRESETS
from netsim.reception import RECEPTION_MODELS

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


@dataclass(frozen=True)
class LossConfig:
    """Per-link packet-loss model, applied to every in-range receiver of a frame.

    Attributes:
        model: ``"none"`` (lossless), ``"bernoulli"`` (independent loss with
            probability `p`), ``"ber"`` (independent bit errors at rate `ber`: a frame
            of L bits is lost with probability ``1 - (1 - ber)^L``),
            ``"gilbert_elliott"`` (two-state Markov chain per directed link, stepping
            once per packet on the link) or
            ``"gilbert_elliott_time"`` (two-state continuous-time chain per directed
            link, exponential good and bad periods in seconds).
        p: Bernoulli loss probability, in [0, 1).
        ber: Bit error rate of the ``ber`` model, in [0, 1); L is 8 times the frame's
            on-air bytes (header included), each fragment a frame.
        p_good_to_bad: Gilbert-Elliott probability, per packet on a link, of moving
            from the good to the bad state, in [0, 1].
        p_bad_to_good: Gilbert-Elliott probability, per packet on a link, of moving
            from the bad to the good state, in (0, 1]; zero would make the bad state
            absorbing and the stationary distribution undefined.
        mean_good_s: Gilbert-Elliott in time: mean duration of a good period, s, in
            (0, inf]; ``inf`` (the default) never leaves the good state.
        mean_bad_s: Gilbert-Elliott in time: mean duration of a bad period, s, in
            (0, inf); ``inf`` would make the bad state absorbing.
        loss_good: Loss probability in the good state (both Gilbert-Elliott
            models), in [0, 1].
        loss_bad: Loss probability in the bad state (both Gilbert-Elliott models),
            in [0, 1].
    """

    model: str = "none"
    p: float = 0.0
    ber: float = 0.0
    p_good_to_bad: float = 0.0
    p_bad_to_good: float = 1.0
    mean_good_s: float = math.inf
    mean_bad_s: float = 1.0
    loss_good: float = 0.0
    loss_bad: float = 1.0

    def __post_init__(self) -> None:
        if self.model not in LOSS_MODELS:
            raise ChannelConfigError(
                f"model={show(self.model)} is not a known loss model; "
                f"allowed: {', '.join(LOSS_MODELS)}"
            )
        # Every field is checked whatever the model, so a typo in an unused
        # parameter cannot lie dormant until someone switches models.
        check_range("p", self.p, 0.0, 1.0, high_open=True)
        check_range("ber", self.ber, 0.0, 1.0, high_open=True)
        check_range("p_good_to_bad", self.p_good_to_bad, 0.0, 1.0)
        check_range("p_bad_to_good", self.p_bad_to_good, 0.0, 1.0, low_open=True)
        check_range("mean_good_s", self.mean_good_s, 0.0, math.inf, low_open=True)
        check_range("mean_bad_s", self.mean_bad_s, 0.0, math.inf, low_open=True, high_open=True)
        check_range("loss_good", self.loss_good, 0.0, 1.0)
        check_range("loss_bad", self.loss_bad, 0.0, 1.0)

    def stationary_bad(self) -> float:
        """Return the Gilbert-Elliott stationary probability of the bad state.

        Returns:
            For ``"gilbert_elliott_time"``, ``lam / (lam + mu)`` with the rates
            ``lam = 1 / mean_good_s`` and ``mu = 1 / mean_bad_s`` (that is,
            ``mean_bad_s / (mean_good_s + mean_bad_s)``, and 0 for an infinite
            `mean_good_s`); otherwise ``p_good_to_bad / (p_good_to_bad +
            p_bad_to_good)``.
        """
        if self.model == "gilbert_elliott_time":
            to_bad, to_good = 1.0 / self.mean_good_s, 1.0 / self.mean_bad_s
            return to_bad / (to_bad + to_good)
        return self.p_good_to_bad / (self.p_good_to_bad + self.p_bad_to_good)

    def mean_loss(self) -> float:
        """Return the long-run fraction of link-packets lost.

        Returns:
            0 for ``"none"``; `p` for ``"bernoulli"``; NaN for ``"ber"`` (the loss
            depends on each frame's length); for both Gilbert-Elliott
            models ``pi_b * loss_bad + (1 - pi_b) * loss_good`` with ``pi_b`` the
            stationary probability of the bad state (`stationary_bad`). In time, it
            is also the long-run fraction of time a link would lose a frame.
        """
        if self.model == "none":
            return 0.0
        if self.model == "bernoulli":
            return float(self.p)
        if self.model == "ber":
            # Depends on each frame's length.
            return math.nan
        pi_bad = self.stationary_bad()
        return pi_bad * self.loss_bad + (1.0 - pi_bad) * self.loss_good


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
        difs_s: 802.11 DIFS = SIFS + 2 slots (34 us).
        cw_min: 802.11 minimum contention window (15): backoff is drawn from
            ``0..cw_min`` slots. Broadcast never doubles it.
        post_backoff: 802.11 DCF: keep a backoff counting down while idle, drawn at
            the start and after each own frame, as ns-3's Txop does (`netsim.mac.
            DcfPostBackoff`); a frame that finds it spent and the medium idle for a
            DIFS goes at once. False (the default): every frame draws its backoff.
        access_jitter_s: 802.11 DCF: a message waits ``U[0, access_jitter_s]`` before it
            enters the DCF (an application's send jitter, as RFC 5148 asks of MANET
            protocols), so that nodes whose sends fall on one instant spread out; 0 (the
            default): none.
        sense_delay_s: 802.11 DCF: how long after a signal starts a node's carrier
            sense turns busy (802.11a's CCA time, 4 us: ns-3 reports busy once the
            preamble is detected); a node whose backoff ends meanwhile transmits. 0 (the
            default): at once.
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
        rx_turnaround_s: Tx-to-Rx turnaround: after its own frame a radio receives
            nothing for this long (ns-3 3.37's LR-WPAN: 192 us, frames arriving then
            are half-duplex drops), >= 0; 0 (the default): it receives at once.
        sifs_s: 802.15.4 interframe spacing after a frame of at most
            `max_sifs_frame_bytes` (macSIFSPeriod, 12 symbols = 192 us): the sender
            starts no CSMA-CA for its next frame before it has passed; >= 0.
        lifs_s: The same after a longer frame (macLIFSPeriod, 40 symbols = 640 us).
        max_sifs_frame_bytes: aMaxSIFSFrameSize (18 bytes of MPDU).
        cca_samples: What a CCA looks at: ``"window"`` (busy if a detectable signal is
            on the air at any time in it) or ``"starts_and_end"`` (ns-3 3.37's
            LrWpanPhy: busy if one is on the air when the CCA ends or one starts
            during it, so a signal that ends inside the window goes unseen).
    """

    kind: str = "none"
    jitter_s: float = 0.01
    slot_s: float = 9e-6
    difs_s: float = 34e-6
    cw_min: int = 15
    backoff_unit_s: float = 320e-6
    min_be: int = 3
    max_be: int = 5
    max_backoffs: int = 4
    cca_s: float = 128e-6
    turnaround_s: float = 0.0
    rx_turnaround_s: float = 0.0
    sifs_s: float = 0.0
    lifs_s: float = 0.0
    max_sifs_frame_bytes: int = 18
    cca_samples: str = "window"
    post_backoff: bool = False
    access_jitter_s: float = 0.0
    sense_delay_s: float = 0.0

    def __post_init__(self) -> None:
        check_choice("kind", self.kind, MAC_KINDS, "MAC")
        check_range("jitter_s", self.jitter_s, 0.0, math.inf, high_open=True)
        check_range("slot_s", self.slot_s, 0.0, math.inf, low_open=True, high_open=True)
        check_range("difs_s", self.difs_s, 0.0, math.inf, high_open=True)
        check_int("cw_min", self.cw_min, 0, 1 << 20)
        check_bool("post_backoff", self.post_backoff)
        check_range("access_jitter_s", self.access_jitter_s, 0.0, math.inf, high_open=True)
        check_range("sense_delay_s", self.sense_delay_s, 0.0, math.inf, high_open=True)
        check_range(
            "backoff_unit_s", self.backoff_unit_s, 0.0, math.inf, low_open=True, high_open=True
        )
        check_int("min_be", self.min_be, 0, 30)
        check_int("max_be", self.max_be, 0, 30)
        if self.max_be < self.min_be:
            raise ChannelConfigError(f"max_be={self.max_be!r} must be >= min_be={self.min_be!r}")
        check_int("max_backoffs", self.max_backoffs, 0, 1000)
        check_range("cca_s", self.cca_s, 0.0, math.inf, high_open=True)
        check_range("turnaround_s", self.turnaround_s, 0.0, math.inf, high_open=True)
        check_range("rx_turnaround_s", self.rx_turnaround_s, 0.0, math.inf, high_open=True)
        check_range("sifs_s", self.sifs_s, 0.0, math.inf, high_open=True)
        check_range("lifs_s", self.lifs_s, 0.0, math.inf, high_open=True)
        check_int("max_sifs_frame_bytes", self.max_sifs_frame_bytes, 0, 10**6)
        check_choice("cca_samples", self.cca_samples, ("window", "starts_and_end"), "CCA rule")


BOLTZMANN_NS3 = 1.3803e-23
#: `PhyConfig.chunks` values.
CHUNK_RULES = ("every_change", "starts_and_end")
"""Boltzmann's constant as ns-3 writes it (J/K)."""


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
            ``10 log10(k T bandwidth_hz / 1 mW) + noise_figure_db``: with an error-rate
            model ns-3's ``k = 1.3803e-23`` J/K and ``T = 290`` K (-173.977 dBm/Hz),
            with ``threshold`` -174 dBm/Hz (`noise_dbm`).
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
        sinr_threshold_db: ``error_model: threshold``: a locked frame is received iff
            its minimum SINR over the frame is ``>=`` this (dB). Finite.
        error_model: ``"threshold"`` (the SINR threshold above), or an error-rate
            model (`netsim.error_rate`): ``"nist"``, ``"yans"``, ``"table"`` (OFDM),
            ``"oqpsk"`` (802.15.4), ``"lora"``; a frame then succeeds with the product
            of its chunks' success probabilities (`netsim.reception_chunks`).
        mode: The modulation and coding the error-rate model evaluates
            (`netsim.error_rate.MODES`: ``ofdm-6mbps`` ... ``ofdm-54mbps``,
            ``oqpsk-250kbps``, ``lora-sf7`` ... ``lora-sf12``); required with an
            error-rate model, of a family it covers.
        lock_sinr_db: Optional (error-rate models, no preamble detection): a free
            receiver locks onto a frame only if its SINR at arrival exceeds this
            (ns-3 LR-WPAN: -5 dB).
        chunks: Error-rate models: when a locked frame's chunk closes.
            ``"every_change"`` (the default; ns-3's Wi-Fi InterferenceHelper): at every
            start or end of any signal, so each chunk has one interference.
            ``"starts_and_end"`` (ns-3 3.37's LrWpanPhy): only when a signal starts or
            the frame ends, with the interference present then, so an interferer that
            ends inside a chunk does not count for it.
        arrival_order: Error-rate models without preamble detection: which of the
            frames that start at one instant a free receiver locks onto. ``"sender"``
            (the default): the first one started; ``"distance"``: the nearest sender's,
            which arrives first (ns-3's propagation delay orders them: LR-WPAN); the
            others are collisions there, and do not count against its lock SINR; and
            a node that starts transmitting in that instant takes none of them
            (half-duplex drops).
        cca_locked: Error-rate models without preamble detection: carrier sense is
            also busy at a receiver while it is locked onto a frame, however weak (ns-3
            3.37's LrWpanPhy reports BUSY_RX so); False (the default): only signals at
            or above `cca_threshold_dbm` make it busy.
        capture_margin_db: Optional (error-rate models; ``None`` = no capture, ns-3's
            default): a frame this much stronger than the locked one, arriving within
            `capture_window_s` of its start, takes the receiver over
            (SimpleFrameCaptureModel: 5 dB).
        capture_window_s: The capture window (16 us), >= 0.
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
    error_model: str = "threshold"
    mode: str | None = None
    lock_sinr_db: float | None = None
    chunks: str = "every_change"
    arrival_order: str = "sender"
    cca_locked: bool = False
    capture_margin_db: float | None = None
    capture_window_s: float = 16e-6
    shadowing_sigma_db: float = 0.0
    fading: str = "none"
    nakagami_m: float = 1.0

    def __post_init__(self) -> None:
        check_finite("tx_power_dbm", self.tx_power_dbm)
        check_choice("path_loss", self.path_loss, PATH_LOSS_MODELS, "path-loss model")
        check_range("exponent", self.exponent, 0.0, math.inf, low_open=True, high_open=True)
        check_finite("reference_loss_db", self.reference_loss_db)
        check_range(
            "reference_distance_m",
            self.reference_distance_m,
            0.0,
            math.inf,
            low_open=True,
            high_open=True,
        )
        check_range("frequency_hz", self.frequency_hz, 0.0, math.inf, low_open=True, high_open=True)
        check_range("system_loss", self.system_loss, 1.0, math.inf, high_open=True)
        check_range("noise_figure_db", self.noise_figure_db, 0.0, math.inf, high_open=True)
        check_range("bandwidth_hz", self.bandwidth_hz, 0.0, math.inf, low_open=True, high_open=True)
        check_finite("sensitivity_dbm", self.sensitivity_dbm)
        if self.preamble_detection_dbm is not None:
            check_finite("preamble_detection_dbm", self.preamble_detection_dbm)
        check_finite("preamble_detection_snr_db", self.preamble_detection_snr_db)
        check_finite("cca_threshold_dbm", self.cca_threshold_dbm)
        check_finite("sinr_threshold_db", self.sinr_threshold_db)
        check_choice("error_model", self.error_model, tuple(ERROR_MODELS), "error model")
        if self.mode is not None:
            check_choice("mode", self.mode, tuple(MODES), "mode")
        if self.error_model != "threshold":
            if self.mode is None:
                raise ChannelConfigError(
                    f"mode=None: error_model={self.error_model!r} needs a mode; "
                    f"allowed: {', '.join(MODES)}"
                )
            family = MODES[self.mode].family
            if self.error_model not in models_for(family):
                raise ChannelConfigError(
                    f"error_model={self.error_model!r} does not cover mode={self.mode!r}; "
                    f"allowed for it: {', '.join(models_for(family))}"
                )
        if self.lock_sinr_db is not None:
            check_finite("lock_sinr_db", self.lock_sinr_db)
        check_choice("chunks", self.chunks, CHUNK_RULES, "chunk rule")
        check_choice("arrival_order", self.arrival_order, ("sender", "distance"), "arrival order")
        check_bool("cca_locked", self.cca_locked)
        if self.preamble_detection_dbm is not None and self.cca_locked:
            raise ChannelConfigError(
                "cca_locked=True: with preamble detection the CCA threshold is the "
                "detection's; allowed with preamble_detection_dbm set: false"
            )
        if self.arrival_order == "distance" and self.preamble_detection_dbm is not None:
            raise ChannelConfigError(
                "arrival_order='distance': preamble detection already picks the strongest "
                "frame of an instant; allowed with preamble_detection_dbm set: sender"
            )
        if self.capture_margin_db is not None:
            check_range("capture_margin_db", self.capture_margin_db, 0.0, math.inf, high_open=True)
        check_range("capture_window_s", self.capture_window_s, 0.0, math.inf, high_open=True)
        check_range("shadowing_sigma_db", self.shadowing_sigma_db, 0.0, math.inf, high_open=True)
        check_choice("fading", self.fading, FADING_MODELS, "fading model")
        check_range("nakagami_m", self.nakagami_m, 0.5, math.inf, high_open=True)

    def noise_dbm(self) -> float:
        """Return thermal noise power: ``10 log10(k T B / 1 mW) + noise_figure_db``.

        With an error-rate model, ``k = 1.3803e-23`` J/K, ns-3's Boltzmann constant, and
        ``T = 290`` K: -173.977 dBm/Hz, so SINRs match ns-3's to the last digit. The
        ``threshold`` model keeps -174 dBm/Hz, the rule of earlier releases, so that its
        results stay exactly as they were.
        """
        if self.error_model == "threshold":
            kt_dbm_per_hz = -174.0
        else:
            kt_dbm_per_hz = 10.0 * math.log10(BOLTZMANN_NS3 * 290.0 * 1e3)
        return kt_dbm_per_hz + 10.0 * math.log10(self.bandwidth_hz) + self.noise_figure_db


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
        queue: Contention levels: what a radio does with a message sent while another
            waits for the air. ``"replace"`` (the default; the newer message replaces
            one not yet on the air, and at most one waits behind one on the air: the
            latest state supersedes, as the protocols want) or ``"fifo"`` (every
            message waits its turn, as ns-3's MAC queues do).
        mac: Medium access.
        phy: Power, path loss, noise, thresholds, shadowing and fading (``sinr`` only).
        backend: ``"netsim"`` (this package's models, the default) or ``"ns3"`` (ns-3
            3.37's 802.11a carries the frames; `netsim.ns3`).
    """

    range_m: float = 10.0
    bitrate_bps: float = 250_000.0
    preamble_s: float = 0.0
    propagation_speed_mps: float = SPEED_OF_LIGHT_MPS
    loss: LossConfig = field(default_factory=LossConfig)
    interference_range_m: float | None = None
    detection_range_m: float | None = None
    header_bytes: int = 0
    max_frame_bytes: int | None = None
    symbol_s: float = 0.0
    phy_overhead_bits: int = 0
    reception: str = "ideal"
    half_duplex: bool = True
    queue: str = "replace"
    mac: MacConfig = field(default_factory=MacConfig)
    phy: PhyConfig = field(default_factory=PhyConfig)
    backend: str = "netsim"

    def __post_init__(self) -> None:
        check_range("range_m", self.range_m, 0.0, math.inf, low_open=True)
        check_range("bitrate_bps", self.bitrate_bps, 0.0, math.inf, low_open=True, high_open=True)
        check_range("preamble_s", self.preamble_s, 0.0, math.inf, high_open=True)
        check_range(
            "propagation_speed_mps", self.propagation_speed_mps, 0.0, math.inf, low_open=True
        )
        if not isinstance(self.loss, LossConfig):
            raise ChannelConfigError(f"loss={self.loss!r} must be a LossConfig")
        if self.interference_range_m is not None:
            check_range("interference_range_m", self.interference_range_m, 0.0, math.inf)
            if self.interference_range_m < self.range_m:
                raise ChannelConfigError(
                    f"interference_range_m={self.interference_range_m!r} must be >= "
                    f"range_m={self.range_m!r}"
                )
        if self.detection_range_m is not None:
            check_range("detection_range_m", self.detection_range_m, 0.0, math.inf)
            if self.detection_range_m < self.range_m:
                raise ChannelConfigError(
                    f"detection_range_m={self.detection_range_m!r} must be >= "
                    f"range_m={self.range_m!r} (a node that can decode a frame can sense it)"
                )
        check_int("header_bytes", self.header_bytes, 0)
        if self.max_frame_bytes is not None:
            check_int("max_frame_bytes", self.max_frame_bytes, 1)
            if self.max_frame_bytes <= self.header_bytes:
                raise ChannelConfigError(
                    f"max_frame_bytes={self.max_frame_bytes!r} must be > "
                    f"header_bytes={self.header_bytes!r}"
                )
        check_range("symbol_s", self.symbol_s, 0.0, math.inf, high_open=True)
        check_int("phy_overhead_bits", self.phy_overhead_bits, 0)
        check_choice("reception", self.reception, RECEPTION_MODELS, "reception model")
        check_bool("half_duplex", self.half_duplex)
        check_choice("queue", self.queue, ("replace", "fifo"), "queue")
        check_choice("backend", self.backend, ("netsim", "ns3"), "backend")
        if not isinstance(self.mac, MacConfig):
            raise ChannelConfigError(f"mac={self.mac!r} must be a MacConfig")
        if not isinstance(self.phy, PhyConfig):
            raise ChannelConfigError(f"phy={self.phy!r} must be a PhyConfig")
        chunked = self.reception == "sinr" and self.phy.error_model != "threshold"
        mode = MODES.get(self.phy.mode) if chunked and self.phy.mode is not None else None
        if mode is not None and mode.family in ("ofdm", "oqpsk"):
            if not math.isclose(self.bitrate_bps, mode.rate_bps):
                raise ChannelConfigError(
                    f"bitrate_bps={self.bitrate_bps!r} does not match phy.mode={mode.name!r}; "
                    f"allowed: {mode.rate_bps:g}"
                )
        if mode is not None and mode.family == "ofdm" and self.preamble_s < 4e-6:
            raise ChannelConfigError(
                f"preamble_s={self.preamble_s!r} must be >= 4e-06 with phy.mode={mode.name!r} "
                "(the OFDM SIGNAL field ends the preamble)"
            )
        if self.backend == "ns3":
            from netsim.ns3 import check_ns3  # the ns-3 backend's own rules

            check_ns3(self)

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

        At this level the medium uses its contention-free transmitter and draws
        nothing beyond the loss model's per-sender streams.
        """
        return (
            self.reception == "ideal" and self.mac.kind == "none" and self.max_frame_bytes is None
        )

    def frame_airtime_s(self, frame_bytes: int) -> float:
        """Return the airtime of one frame of `frame_bytes` bytes (header included).

        ``preamble_s + (phy_overhead_bits + 8 frame_bytes) / bitrate_bps``, the data
        part rounded up to whole symbols when `symbol_s` > 0.
        """
        if self.symbol_s > 0.0:
            bits_per_symbol = self.bitrate_bps * self.symbol_s
            n_symbols = math.ceil(
                (self.phy_overhead_bits + 8 * frame_bytes) / bits_per_symbol - 1e-9
            )
            return self.preamble_s + n_symbols * self.symbol_s
        if self.phy_overhead_bits:
            return self.preamble_s + (self.phy_overhead_bits + 8.0 * frame_bytes) / self.bitrate_bps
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
            shown = key if len(str(key)) <= 60 else show(key, 60)
            raise ChannelConfigError(
                f"{prefix}{shown} is not a known key; allowed: {', '.join(listed)}"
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
    by one. ``null`` values are passed as ``None``. For Gilbert-Elliott, ``loss`` may
    give ``mean_loss`` and ``mean_burst`` instead of the chain's four keys, and for
    Gilbert-Elliott in time ``mean_loss`` and ``mean_burst_s`` instead of its four
    (`netsim.loss.loss_from_means`).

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
        raise ChannelConfigError(f"channel={show(mapping)} must be a mapping")
    if set(mapping) == {"channel"} and isinstance(mapping["channel"], dict):
        mapping = mapping["channel"]
    values = dict(mapping)
    preset = values.pop("preset", None)
    if preset is not None:
        if preset not in PRESETS:
            raise ChannelConfigError(
                f"channel.preset={show(preset)} is not a known preset; "
                f"allowed: {', '.join(PRESETS)}"
            )
        values = _merge(PRESETS[preset], values)
    sections: dict[str, object] = {}
    for name, cls in _SECTIONS.items():
        section = values.pop(name, None)
        if section is None:
            section = {}
        if not isinstance(section, dict):
            raise ChannelConfigError(f"channel.{name}={show(section)} must be a mapping")
        if name == "loss":
            try:
                section = loss_from_means(section)
            except ValueError as error:
                raise ChannelConfigError(str(error)) from None
        sections[name] = _build(cls, section, f"channel.{name}.", {})
    return _build(ChannelConfig, values, "channel.", sections)  # type: ignore[return-value]
