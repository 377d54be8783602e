"""Which model reads each channel key, so that a key no configured model reads is caught.

`channel_config_from_mapping` checks every value whatever the models; this module
answers the other question: of the keys a user wrote, which ones the chosen loss model,
MAC, reception level and PHY never look at (``loss: {model: gilbert_elliott, p: 0.3}``
runs without loss: `p` is Bernoulli's). Keys a preset fills in are never reported,
only those written in the mapping itself.
"""

from __future__ import annotations

from collections.abc import Callable

from netsim.presets import PRESETS

__all__ = ["explicit_keys", "unread_keys"]

_GILBERT_ELLIOTT = ("p_good_to_bad", "p_bad_to_good", "mean_burst")
_GILBERT_ELLIOTT_TIME = ("mean_good_s", "mean_bad_s", "mean_burst_s")
_EITHER_GILBERT_ELLIOTT = ("loss_good", "loss_bad", "mean_loss")
_GILBERT_ELLIOTT_MODELS = ("gilbert_elliott", "gilbert_elliott_time")
_DCF = ("slot_s", "difs_s", "cw_min", "post_backoff", "access_jitter_s", "sense_delay_s")
_CSMA_802154 = (
    "backoff_unit_s", "min_be", "max_be", "max_backoffs", "cca_s", "turnaround_s",
    "sifs_s", "lifs_s", "max_sifs_frame_bytes", "cca_samples", "rx_turnaround_s",
)  # fmt: skip
_SENSING_MACS = ("csma", "csma_802154")
_ERROR_RATE_ONLY = (
    "mode", "lock_sinr_db", "chunks", "arrival_order", "cca_locked", "capture_margin_db",
    "capture_window_s",
)  # fmt: skip


class _Selected:
    """The model names a mapping selects, with the preset and the defaults applied."""

    def __init__(self, mapping: dict[str, object]) -> None:
        preset = mapping.get("preset")
        base = PRESETS.get(preset, {}) if isinstance(preset, str) else {}
        self.reception = mapping.get("reception", base.get("reception", "ideal"))
        self.loss = _section_value(mapping, base, "loss", "model", "none")
        self.mac = _section_value(mapping, base, "mac", "kind", "none")
        self.detection_range_m = mapping.get("detection_range_m", base.get("detection_range_m"))
        self.error_model = _section_value(mapping, base, "phy", "error_model", "threshold")
        self.backend = mapping.get("backend", "netsim")


def _section_value(
    mapping: dict[str, object], base: dict[str, object], section: str, key: str, default: str
) -> object:
    for source in (mapping, base):
        values = source.get(section)
        if isinstance(values, dict) and key in values:
            return values[key]
    return default


def _carrier_sense(sel: _Selected) -> bool:
    return sel.reception in ("ideal", "unit_disk") and sel.mac in _SENSING_MACS


#: Dotted key -> (does this configuration read it, which configurations do).
_READERS: dict[str, tuple[Callable[[_Selected], bool], str]] = {
    "loss.p": (lambda s: s.loss == "bernoulli", "loss.model bernoulli"),
    "loss.ber": (lambda s: s.loss == "ber", "loss.model ber"),
    **{
        f"loss.{key}": (lambda s: s.loss == "gilbert_elliott", "loss.model gilbert_elliott")
        for key in _GILBERT_ELLIOTT
    },
    **{
        f"loss.{key}": (
            lambda s: s.loss == "gilbert_elliott_time",
            "loss.model gilbert_elliott_time",
        )
        for key in _GILBERT_ELLIOTT_TIME
    },
    **{
        f"loss.{key}": (
            lambda s: s.loss in _GILBERT_ELLIOTT_MODELS,
            "loss.model gilbert_elliott or gilbert_elliott_time",
        )
        for key in _EITHER_GILBERT_ELLIOTT
    },
    "mac.jitter_s": (lambda s: s.mac == "jitter", "mac.kind jitter"),
    **{f"mac.{key}": (lambda s: s.mac == "csma", "mac.kind csma") for key in _DCF},
    **{
        f"mac.{key}": (lambda s: s.mac == "csma_802154", "mac.kind csma_802154")
        for key in _CSMA_802154
    },
    "queue": (
        lambda s: (s.reception != "ideal" or s.mac != "none") and s.backend != "ns3",
        "a contention level (reception unit_disk or sinr, or a MAC) of backend netsim "
        "(ns-3 queues every message)",
    ),
    "half_duplex": (
        lambda s: s.reception in ("unit_disk", "sinr"),
        "reception unit_disk or sinr",
    ),
    "range_m": (lambda s: s.reception in ("ideal", "unit_disk"), "reception ideal or unit_disk"),
    "detection_range_m": (
        _carrier_sense,
        "mac.kind csma or csma_802154 (carrier sense) with reception ideal or unit_disk",
    ),
    "interference_range_m": (
        lambda s: s.reception == "unit_disk" or (_carrier_sense(s) and s.detection_range_m is None),
        "reception unit_disk (or, as the carrier-sense range when detection_range_m is not "
        "given, a csma MAC at reception ideal)",
    ),
}


def explicit_keys(mapping: dict[str, object]) -> list[str]:
    """The dotted keys written in a ``channel:`` mapping (``loss.p``, ``range_m``, ...)."""
    if set(mapping) == {"channel"} and isinstance(mapping["channel"], dict):
        mapping = mapping["channel"]
    keys = []
    for key, value in mapping.items():
        if key in ("loss", "mac", "phy") and isinstance(value, dict):
            keys.extend(f"{key}.{inner}" for inner in value)
        else:
            keys.append(str(key))
    return keys


def unread_keys(mapping: dict[str, object]) -> dict[str, str]:
    """The keys written in `mapping` that the models it configures never read.

    Args:
        mapping: a ``channel:`` section, as `channel_config_from_mapping` takes it
            (its values are not checked here).

    Returns:
        Dotted key (``loss.p``) -> the configurations that do read it
        (``loss.model bernoulli``), in the mapping's order.
    """
    if set(mapping) == {"channel"} and isinstance(mapping["channel"], dict):
        mapping = mapping["channel"]
    selected = _Selected(mapping)
    unread = {}
    for key in explicit_keys(mapping):
        if key.startswith("phy."):
            name = key[4:]
            if selected.reception != "sinr":
                unread[key] = "reception sinr"
            elif name == "sinr_threshold_db" and selected.error_model != "threshold":
                unread[key] = "phy.error_model threshold"
            elif name in _ERROR_RATE_ONLY and selected.error_model == "threshold":
                unread[key] = "phy.error_model nist, yans, table, oqpsk or lora"
            continue
        reads, readers = _READERS.get(key, (lambda _s: True, ""))
        if not reads(selected):
            unread[key] = readers
    return unread
