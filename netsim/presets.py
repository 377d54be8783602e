"""Named radio presets: nested defaults that explicit scenario keys override.

Each preset is a plain mapping of `netsim.config.ChannelConfig` fields, with the
``loss``, ``mac`` and ``phy`` sections as nested mappings, as a scenario file gives
them; `netsim.config.channel_config_from_mapping` merges and validates them.
"""

from __future__ import annotations

__all__ = ["PRESETS"]

PRESETS: dict[str, dict[str, object]] = {
    # 802.11a/g/p broadcast at the lowest basic rate, 6 Mbps OFDM, on ns-3's default
    # Wi-Fi channel, with its default error model (AWGN tables) and preamble detection.
    # Airtime = 20 us + ceil((16 + 6 + 8 bytes) / 24) * 4 us; 36 bytes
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
        "mac": {"kind": "csma", "slot_s": 9e-6, "difs_s": 34e-6, "cw_min": 15},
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
            "error_model": "table",
            "mode": "ofdm-6mbps",
        },
    },
    # IEEE 802.15.4 O-QPSK at 2.4 GHz: 250 kbps; 6-byte PHY header (4 preamble + SFD +
    # PHR) = 192 us; 11 bytes of MAC header + FCS per frame; PSDU <= 127 bytes, so a
    # 160-byte message needs 2 frames. Unslotted CSMA-CA. Radio figures of a CC2420-
    # class transceiver: 0 dBm, sensitivity -95 dBm, CCA -77 dBm, NF 10 dB over 2 MHz;
    # ns-3's LR-WPAN error model (O-QPSK BER, IEEE 802.15.4 Annex E), locking onto a
    # frame whose SINR at arrival exceeds -5 dB, as ns-3's LrWpanPhy does. Reference loss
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
            "sifs_s": 192e-6,
            "lifs_s": 640e-6,
            "cca_samples": "starts_and_end",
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
            "error_model": "oqpsk",
            "mode": "oqpsk-250kbps",
            "lock_sinr_db": -5.0,
        },
    },
    # LoRa SF7, BW 125 kHz, CR 4/5 at 868 MHz: bit rate 7 * 125e3 / 2^7 * 4/5 =
    # 5468.75 bps; symbol 1.024 ms. Airtime approximates Semtech's formula: preamble
    # 8 + 4.25 symbols plus the 8 fixed payload symbols = 20.736 ms, then 20 header +
    # 16 CRC bits + 8 bits per byte at 5468.75 bps (no rounding to symbols): 20 bytes
    # on air -> 56.6 ms (Semtech: 56.6 ms). 13 bytes of LoRaWAN MAC overhead per frame,
    # 255-byte PHY payload limit. 20 dBm, sensitivity -123 dBm (SX1276, SF7/125 kHz),
    # NF 6 dB; bit errors from the SF7 curve fit of Van den Abeele et al. 2017 (91% of
    # 20-byte frames pass at -7.5 dB, the SF7 demodulation floor; co-SF capture is
    # then optimistic: Bor et al. 2016 measure a 6 dB capture threshold). Pure ALOHA
    # (mac none), as in LoRaWAN class A: pair it with mac.kind jitter for synchronised rounds.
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
            "error_model": "lora",
            "mode": "lora-sf7",
        },
    },
}
"""Named radio presets: nested defaults that explicit keys override."""

# IEEE 802.15.4 as ns-3 3.37's LR-WPAN has it, for channel.backend ns3 and for netsim
# on the same physics (the ns-3 cross-check). The MAC, frames and timing are the
# 802.15.4 preset's; the receiver is ns-3's, whose LrWpanPhy fixes it:
# - noise kT over its 5 MHz of spectrum bins, no noise figure: -106.99 dBm;
# - no sensitivity: it locks onto any frame whose SINR at arrival exceeds -5 dB, so
#   the floor here sits just below that, at -112 dBm;
# - its CCA is busy while it is locked onto a frame (phy.cca_locked) or the power
#   reaches -96.58 dBm, 10 dB above its -106.58 dBm reference;
# - its chunks close only when a signal starts or the frame ends (phy.chunks);
# - after its own frame it is deaf for the Tx-to-Rx turnaround (mac.rx_turnaround_s);
# - of frames that start at one instant it locks onto the nearest sender's, which
#   arrives first (phy.arrival_order).
# ns-3's MAC queues every request: fifo. Range (half of the 127-byte frames get
# through at -0.7 dB SNR): about 160 m.
PRESETS["802.15.4-ns3"] = {
    **PRESETS["802.15.4"],
    "range_m": 160.0,
    "queue": "fifo",
    "mac": {**PRESETS["802.15.4"]["mac"], "rx_turnaround_s": 192e-6},  # type: ignore[dict-item]
    "phy": {
        **PRESETS["802.15.4"]["phy"],  # type: ignore[dict-item]
        "noise_figure_db": 0.0,
        "bandwidth_hz": 5e6,
        "sensitivity_dbm": -112.0,
        "cca_threshold_dbm": -96.58,
        "cca_locked": True,
        "chunks": "starts_and_end",
        "arrival_order": "distance",
    },
}
