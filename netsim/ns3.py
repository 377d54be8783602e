"""ns-3 as a channel backend: the same radios over ns-3 3.37's Wi-Fi or LR-WPAN, one key.

`Ns3Medium` implements `netsim.interface.Channel`. Each radio's messages go to a small
C++ program (``netsim/ns3_bridge.cc``) built against Debian's ns-3 (``apt-get install
libns3-dev libns3.37 g++``) on first use, into a cache folder (``NETSIM_NS3_CACHE``,
default ``~/.cache/netsim``), named by a hash of its source. It speaks a line protocol
over pipes (the source's header documents it): node positions, messages to send (time,
sender, id, the bytes of each frame), and back every data frame's start, every
delivery, every PHY drop with its time and reason, and each message's end.

Two radios, chosen by ``mac.kind``: ``csma`` runs ns-3's 802.11a ad hoc broadcast
(`check_ns3` lists what it takes); ``csma_802154`` runs ns-3's IEEE 802.15.4 LR-WPAN
(2.4 GHz O-QPSK, unslotted CSMA-CA, broadcast without ACK), starting from preset
``802.15.4-ns3``: a message longer than a frame is cut into frames here, as netsim
cuts it, and the bridge sends them one after another; it is delivered where every
frame arrived, and dropped whole when a frame finds no clear channel.

Time: SimPy owns it. A bridge process lets every SimPy process of the current instant
run (so every frame sent now is handed over), then asks ns-3 to advance to the next
SimPy event. In a reactive run (async mode: an agent may act on a reception at once)
ns-3 stops at the first delivery instant, which SimPy then processes before ns-3 goes
on, so no message is delivered out of order and no frame is sent into ns-3's past. A
sync run needs no early stop: its agents act only at round starts, which are SimPy
events. Positions are pushed before every message that is handed over.

What is not ns-3's comes from a netsim medium built on the same configuration and
positions, which never carries a frame: the link graph, the neighbours, the airtime
formula and the topology-change count.

Counters, as netsim counts them: ``frames``, ``bytes_sent`` (MPDU bytes) and
``airtime_s`` from ns-3's data frames, ``transmissions`` from messages' first frames;
``receptions`` from whole messages delivered; ``drops_mac_give_up`` per message given
up. Every other receiver of a message that left the air whole is counted once, by the
first of its frames that it lost, under ns-3's reason (`REASONS`, `LRWPAN_REASONS`); a
frame the receiver could not start on (Wi-Fi: a failed preamble detection; LR-WPAN:
SINR at most -5 dB at its start) is counted as netsim counts it, ``drops_range`` where
the pair is out of range by mean power and ``drops_sinr`` otherwise; a receiver that
ns-3 reports nothing for (a signal below the Wi-Fi sensitivity, which YANS does not
deliver at all) is counted in ``drops_range``.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import networkx as nx
import numpy as np
import simpy

from netsim._checks import ChannelConfigError
from netsim.config import ChannelConfig
from netsim.medium import Medium
from netsim.mobility import Mobility
from netsim.radio import Delivery, Radio, check_size

__all__ = [
    "INSTALL", "LRWPAN_REASONS", "REASONS", "Ns3Medium", "Ns3Unavailable", "bridge_binary",
    "check_ns3",
]  # fmt: skip

#: What to install when ns-3 or a compiler is missing.
INSTALL = "apt-get install libns3-dev libns3.37 g++"
SOURCE = Path(__file__).with_name("ns3_bridge.cc")
LIBS = (
    "-lns3-wifi -lns3-lr-wpan -lns3-mobility -lns3-propagation -lns3-network -lns3-core "
    "-lns3-energy -lns3-spectrum -lns3-antenna"
).split()

#: ns-3's PHY drop reason -> the counter it is added to.
REASONS = {
    "TXING": "drops_half_duplex",
    "RXING": "drops_collision",
    "BUSY_DECODING_PREAMBLE": "drops_collision",
    "PREAMBLE_DETECTION_PACKET_SWITCH": "drops_collision",
    "FRAME_CAPTURE_PACKET_SWITCH": "drops_collision",
    "PREAMBLE_DETECT_FAILURE": "drops_sinr",
    "L_SIG_FAILURE": "drops_sinr",
    "SIG_A_FAILURE": "drops_sinr",
    "SIG_B_FAILURE": "drops_sinr",
    "RECEPTION_ABORTED_BY_TX": "drops_half_duplex",
}
#: The bridge's LR-WPAN drop reason -> the counter (``WEAK``: see `Ns3Medium`).
LRWPAN_REASONS = {
    "RXING": "drops_collision",
    "TXING": "drops_half_duplex",
    "CORRUPT": "drops_sinr",
    "LOSS": "drops_loss",
    "WEAK": "drops_sinr",
}
#: LrWpanPhy's lock power on a quiet channel (noise -106.99 dBm, -5 dB SINR), rounded
#: down: preset ``802.15.4-ns3``'s sensitivity.
LRWPAN_LOCK_DBM = -112.0
#: LrWpanPhy's energy-detection CCA threshold: 10 dB above its -106.58 dBm reference.
LRWPAN_ED_DBM = -96.58
#: OFDM rates ns-3's 802.11a supports, in Mb/s.
RATES = (6, 9, 12, 18, 24, 36, 48, 54)


class Ns3Unavailable(RuntimeError):
    """ns-3 or a C++ compiler is missing; the message names the apt command."""


def _cache_dir() -> Path:
    base = os.environ.get("NETSIM_NS3_CACHE")
    return Path(base) if base else Path.home() / ".cache" / "netsim"


def bridge_binary() -> Path:
    """The bridge program, compiled now if this source has not been (atomic rename).

    Raises:
        Ns3Unavailable: no compiler or no ns-3 headers, or the build failed.
    """
    digest = hashlib.sha256(SOURCE.read_bytes()).hexdigest()[:16]
    target = _cache_dir() / f"ns3-bridge-{digest}"
    if target.is_file() and os.access(target, os.X_OK):
        return target
    compiler = os.environ.get("CXX", "g++")
    if shutil.which(compiler) is None:
        raise Ns3Unavailable(f"channel.backend ns3 needs a C++ compiler ({compiler}); {INSTALL}")
    if not Path("/usr/include/ns3/wifi-module.h").is_file():
        raise Ns3Unavailable(
            f"channel.backend ns3 needs ns-3 3.37 (no /usr/include/ns3); {INSTALL}"
        )
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=target.name + ".", dir=target.parent)
    os.close(fd)
    try:
        build = subprocess.run(
            [compiler, "-std=c++17", "-O2", "-o", tmp, str(SOURCE), *LIBS],
            capture_output=True, text=True, check=False,
        )  # fmt: skip
        if build.returncode != 0:
            first = (build.stderr.strip().splitlines() or ["no output"])[0]
            raise Ns3Unavailable(f"building the ns-3 bridge failed ({first[:200]}); {INSTALL}")
        os.chmod(tmp, 0o755)
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


def check_ns3(config: ChannelConfig) -> None:
    """Refuse a configuration the ns-3 backend cannot express, naming the key.

    ``mac.kind: csma`` runs ns-3's 802.11a ad hoc broadcast: DCF, the YANS channel with
    log-distance path loss, an OFDM rate, preamble detection or none, and the
    ``table``, ``nist`` or ``yans`` error model. ``mac.kind: csma_802154`` runs ns-3's
    LR-WPAN as preset ``802.15.4-ns3`` has it: its transmit power, path loss and the
    CSMA-CA exponents and backoffs may change; the rest is fixed by ns-3. Both take
    loss ``none`` or ``bernoulli``.
    """

    def refuse(key: str, value, allowed: str) -> None:
        raise ChannelConfigError(
            f"{key} = {value!r}: the ns-3 backend cannot express it; allowed: {allowed}"
        )

    def fixed(items, what: str) -> None:
        for key, value, want in items:
            if not np.isclose(value, want, rtol=1e-9, atol=0.0):
                refuse(key, value, f"{want} ({what})")

    phy = config.phy
    if config.reception != "sinr":
        refuse("reception", config.reception,
               "sinr (ns-3's PHY; start from preset wifi-6mbps or 802.15.4-ns3)")  # fmt: skip
    if config.mac.kind == "csma":
        _check_wifi(config, refuse, fixed)
    elif config.mac.kind == "csma_802154":
        _check_lrwpan(config, refuse, fixed)
    else:
        refuse("mac.kind", config.mac.kind,
               "csma (ns-3's 802.11 DCF) or csma_802154 (ns-3's LR-WPAN CSMA-CA)")  # fmt: skip
    if phy.path_loss != "log_distance":
        refuse("phy.path_loss", phy.path_loss, "log_distance")
    if phy.fading != "none":
        refuse("phy.fading", phy.fading, "none")
    if phy.shadowing_sigma_db != 0.0:
        refuse("phy.shadowing_sigma_db", phy.shadowing_sigma_db, "0")
    if phy.capture_margin_db is not None:
        refuse("phy.capture_margin_db", phy.capture_margin_db, "none")
    if config.loss.model not in ("none", "bernoulli"):
        refuse("loss.model", config.loss.model, "none or bernoulli (a post-reception error model)")
    if not config.half_duplex:
        refuse("half_duplex", config.half_duplex, "true")


def _check_wifi(config: ChannelConfig, refuse, fixed) -> None:
    phy, mac = config.phy, config.mac
    if not mac.post_backoff:
        refuse("mac.post_backoff", mac.post_backoff, "true (ns-3's DCF always keeps one)")
    if not np.isclose(mac.sense_delay_s, 4e-6, rtol=1e-9, atol=0.0):
        refuse("mac.sense_delay_s", mac.sense_delay_s,
               "4e-06 (ns-3's CCA turns busy once a preamble is detected, 4 us in)")  # fmt: skip
    fixed((("mac.slot_s", mac.slot_s, 9e-6), ("mac.difs_s", mac.difs_s, 34e-6),
           ("mac.cw_min", mac.cw_min, 15), ("header_bytes", config.header_bytes, 36),
           ("preamble_s", config.preamble_s, 20e-6)), "802.11a in ns-3")  # fmt: skip
    if phy.error_model not in ("table", "nist", "yans"):
        refuse("phy.error_model", phy.error_model, "table, nist or yans")
    mode = phy.mode or ""
    rate = mode.removeprefix("ofdm-").removesuffix("mbps")
    if not (mode.startswith("ofdm-") and rate.isdigit() and int(rate) in RATES):
        refuse("phy.mode", phy.mode, ", ".join(f"ofdm-{r}mbps" for r in RATES))
    if not np.isclose(config.bitrate_bps, int(rate) * 1e6):
        refuse("bitrate_bps", config.bitrate_bps, f"{int(rate) * 1e6:g} (the rate of {mode})")
    if phy.lock_sinr_db is not None:
        refuse("phy.lock_sinr_db", phy.lock_sinr_db, "none")
    if config.max_frame_bytes is not None:
        refuse("max_frame_bytes", config.max_frame_bytes, "none (no fragmentation)")
    if phy.chunks != "every_change":
        refuse("phy.chunks", phy.chunks, "every_change (ns-3's InterferenceHelper)")


def _check_lrwpan(config: ChannelConfig, refuse, fixed) -> None:
    phy, mac = config.phy, config.mac
    what = "IEEE 802.15.4 in ns-3 3.37's LR-WPAN; start from preset 802.15.4-ns3"
    fixed((("mac.backoff_unit_s", mac.backoff_unit_s, 320e-6), ("mac.cca_s", mac.cca_s, 128e-6),
           ("mac.turnaround_s", mac.turnaround_s, 192e-6),
           ("mac.rx_turnaround_s", mac.rx_turnaround_s, 192e-6), ("mac.sifs_s", mac.sifs_s, 192e-6),
           ("mac.lifs_s", mac.lifs_s, 640e-6),
           ("mac.max_sifs_frame_bytes", mac.max_sifs_frame_bytes, 18),
           ("header_bytes", config.header_bytes, 11), ("preamble_s", config.preamble_s, 192e-6),
           ("bitrate_bps", config.bitrate_bps, 250e3),
           ("max_frame_bytes", config.max_frame_bytes or 0, 127),
           ("symbol_s", config.symbol_s, 0.0),
           ("phy_overhead_bits", config.phy_overhead_bits, 0)), what)  # fmt: skip
    if mac.cca_samples != "starts_and_end":
        refuse("mac.cca_samples", mac.cca_samples, f"starts_and_end ({what})")
    if not 3 <= mac.max_be <= 8:
        refuse("mac.max_be", mac.max_be, "3 to 8 (macMaxBE)")
    if not 0 <= mac.max_backoffs <= 5:
        refuse("mac.max_backoffs", mac.max_backoffs, "0 to 5 (macMaxCSMABackoffs)")
    if phy.error_model != "oqpsk":
        refuse("phy.error_model", phy.error_model, f"oqpsk ({what})")
    if phy.mode != "oqpsk-250kbps":
        refuse("phy.mode", phy.mode, "oqpsk-250kbps")
    if phy.preamble_detection_dbm is not None:
        refuse("phy.preamble_detection_dbm", phy.preamble_detection_dbm, "none")
    # LrWpanPhy's receiver: noise kT over 5 MHz, lock above -5 dB SINR, no sensitivity.
    receiver = "ns-3's LrWpanPhy fixes it; start from preset 802.15.4-ns3"
    fixed((("phy.noise_figure_db", phy.noise_figure_db, 0.0),
           ("phy.bandwidth_hz", phy.bandwidth_hz, 5e6),
           ("phy.lock_sinr_db", phy.lock_sinr_db if phy.lock_sinr_db is not None else np.nan,
            -5.0),
           ("phy.cca_threshold_dbm", phy.cca_threshold_dbm, LRWPAN_ED_DBM)), receiver)  # fmt: skip
    if not phy.cca_locked:
        refuse("phy.cca_locked", phy.cca_locked, f"true ({receiver}: busy while locked)")
    if phy.sensitivity_dbm > LRWPAN_LOCK_DBM:
        refuse("phy.sensitivity_dbm", phy.sensitivity_dbm,
               f"at most {LRWPAN_LOCK_DBM} ({receiver}: no sensitivity)")  # fmt: skip
    if phy.chunks != "starts_and_end":
        refuse("phy.chunks", phy.chunks, f"starts_and_end ({receiver})")
    if phy.arrival_order != "distance":
        refuse("phy.arrival_order", phy.arrival_order,
               "distance (ns-3 delivers each frame after its flight time)")  # fmt: skip


class _Bridge:
    """The running bridge program and its line protocol."""

    def __init__(self, config: ChannelConfig, n: int, seed: int, run: int) -> None:
        self._proc = subprocess.Popen(
            [str(bridge_binary())], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, bufsize=1,
        )  # fmt: skip
        phy = config.phy
        fields = {
            "n": n, "seed": seed, "run": run, "speed": config.propagation_speed_mps,
            "exponent": phy.exponent, "refLoss": phy.reference_loss_db,
            "refDistance": phy.reference_distance_m, "txPower": phy.tx_power_dbm,
            "lossP": config.loss.p if config.loss.model == "bernoulli" else 0.0,
        }  # fmt: skip
        if config.mac.kind == "csma_802154":
            mac = config.mac
            fields.update(radio="lrwpan", minBE=mac.min_be, maxBE=mac.max_be,
                          maxBackoffs=mac.max_backoffs)  # fmt: skip
        else:
            pd = phy.preamble_detection_dbm
            fields.update({
                "radio": "wifi", "rxSensitivity": phy.sensitivity_dbm,
                "ccaSensitivity": phy.cca_threshold_dbm, "noiseFigure": phy.noise_figure_db,
                "errorModel": phy.error_model, "pd": int(pd is not None),
                "pdSnr": phy.preamble_detection_snr_db, "pdRssi": pd if pd is not None else -82.0,
                "rate": (phy.mode or "").removeprefix("ofdm-").removesuffix("mbps"),
            })  # fmt: skip
        self.command("config " + " ".join(f"{k}={v!r}".replace("'", "") for k, v in fields.items()))
        self._expect("ready")

    def command(self, line: str) -> None:
        assert self._proc.stdin is not None
        try:
            self._proc.stdin.write(line + "\n")
        except BrokenPipeError:
            self._died()

    def _expect(self, word: str) -> str:
        line = self._readline()
        if not line.startswith(word):
            raise RuntimeError(f"ns-3 bridge: expected {word!r}, got {line!r}")
        return line

    def _readline(self) -> str:
        assert self._proc.stdout is not None
        self._proc.stdin.flush()
        line = self._proc.stdout.readline()
        if not line:
            self._died()
        return line.rstrip("\n")

    def _died(self):
        err = self._proc.stderr.read() if self._proc.stderr else ""
        raise RuntimeError(f"ns-3 bridge stopped: {err.strip()[:300] or 'no message'}")

    def advance(self, until_ns: int, stop_on_rx: bool) -> tuple[list[list[str]], int]:
        """Run ns-3 to ``until_ns`` (or its first delivery); the reported lines and its time."""
        self.command(f"advance {until_ns} {int(stop_on_rx)}")
        lines = []
        while True:
            line = self._readline()
            if line.startswith("at "):
                return lines, int(line.split()[1])
            lines.append(line.split())

    def close(self) -> None:
        if self._proc.poll() is None:
            try:
                self.command("quit")
                self._proc.stdin.close()
                self._proc.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                self._proc.kill()


class _Message:
    """A message handed to ns-3 and what became of it."""

    __slots__ = ("delivered", "done", "lost", "payload", "sender", "sent_s", "size")

    def __init__(self, sender: int, payload: object, size: int, sent_s: float) -> None:
        self.sender = sender
        self.payload = payload
        self.size = size
        self.sent_s = sent_s  # handed over; its first frame's start once it is on the air
        self.delivered: set[int] = set()
        self.lost: dict[int, str] = {}  # receiver -> the counter of its first lost frame
        self.done = False  # its last frame left the air


class Ns3Medium:
    """A `netsim.interface.Channel` whose frames ns-3 carries.

    Args:
        env: the SimPy environment.
        config: a channel configuration `check_ns3` accepts.
        positions_m: ``(n, 2)`` start positions.
        rng: the channel stream; ns-3's seed and run number are drawn from it.
        mobility: where the nodes are over time (pushed to ns-3 before each frame).
        reactive: stop ns-3 at every delivery instant (async mode).
    """

    def __init__(
        self,
        env: simpy.Environment,
        config: ChannelConfig,
        positions_m: np.ndarray,
        rng: np.random.Generator,
        mobility: Mobility | None = None,
        reactive: bool = False,
    ) -> None:
        check_ns3(config)
        self.env = env
        self.config = config
        # The geometry, airtime and topology count: netsim's, never carrying a frame.
        self._shadow = Medium(env, config, positions_m, np.random.default_rng(0), mobility=mobility)
        self.n_nodes = self._shadow.n_nodes
        seed, run = (int(v) for v in rng.integers(1, 2**31 - 1, size=2))
        self._jitter_rngs = rng.spawn(self._shadow.n_nodes)
        self._bridge = _Bridge(config, self.n_nodes, seed, run)
        self._mobility = mobility if mobility is not None and mobility.moving else None
        self._reactive = reactive
        self._radios = [Radio(env, i, self) for i in range(self.n_nodes)]
        self._lrwpan = config.mac.kind == "csma_802154"
        self._reasons = LRWPAN_REASONS if self._lrwpan else REASONS
        self._messages: dict[int, _Message] = {}
        self._next_id = 0
        self._counts = dict.fromkeys(
            ("transmissions", "bytes_sent", "receptions", "drops_range", "drops_loss", "frames",
             "drops_collision", "drops_half_duplex", "drops_sensitivity", "drops_sinr",
             "drops_mac_give_up", "drops_superseded"), 0,
        )  # fmt: skip
        self._airtime_s = 0.0
        self._busy: list[tuple[float, float]] = []
        self._pushed_at: float | None = None
        self._push_positions(0.0)
        self._wake = env.event()
        env.process(self._clock())

    # The Channel interface ---------------------------------------------------------

    @property
    def positions_m(self) -> np.ndarray:
        """Read-only ``(n, 2)`` positions (as the netsim geometry has them)."""
        return self._shadow.positions_m

    def radio(self, node: int) -> Radio:
        """The port of `node`."""
        return self._radios[node]

    def neighbours(self, node: int) -> np.ndarray:
        """Nodes whose mean received power from `node` passes the reception thresholds."""
        return self._shadow.neighbours(node)

    def graph(self) -> nx.Graph:
        """The connectivity graph, by mean received power."""
        return self._shadow.graph()

    def airtime_s(self, size_bytes: int) -> float:
        """On-air time of a message of `size_bytes` (802.11a OFDM, header included)."""
        return self._shadow.airtime_s(size_bytes)

    def counts(self) -> dict[str, float | int]:
        """The counters so far: ns-3's frames, receptions and drops; netsim's topology."""
        out: dict[str, float | int] = dict(self._counts)
        # Each other receiver of a message that left the air whole and did not get it:
        # once, by its first lost frame's reason (none reported: out of range).
        for message in self._messages.values():
            if not message.done:
                continue
            for receiver in range(self.n_nodes):
                if receiver != message.sender and receiver not in message.delivered:
                    out[message.lost.get(receiver, "drops_range")] += 1
        out["airtime_s"] = self._airtime_s
        out["topology_changes"] = int(self._shadow.counts()["topology_changes"])
        now = self.env.now
        out["busy_fraction"] = _union_length(self._busy) / now if now > 0 else 0.0
        return out

    def close(self) -> None:
        """Stop the bridge program."""
        self._bridge.close()

    # The transmitter the radios use -------------------------------------------------

    def send(self, node: int, payload: object, size_bytes: int) -> None:
        """Hand a message to ns-3 (after its send jitter; every one is queued)."""
        size = check_size(size_bytes)
        config = self.config
        if self._lrwpan:
            # Cut into frames as netsim cuts it: the payload bytes of each.
            sizes = [f - config.header_bytes for f in config.fragment_sizes(size)]
        else:
            if size + config.header_bytes > 2304 + 36:
                raise ChannelConfigError(
                    f"a {size}-byte message exceeds the 802.11 MSDU limit (2304 bytes) of the "
                    "ns-3 backend, which does not fragment"
                )
            sizes = [max(size, 8)]  # the frame's id rides in its first 8 bytes
        now = self.env.now
        if self._mobility is not None:
            self._push_positions(now)
            self._shadow._move(node)  # the sender's links of this instant, as netsim has them
        message_id = self._next_id
        self._next_id += 1
        self._messages[message_id] = _Message(node, payload, size, now)
        jitter = config.mac.access_jitter_s if config.mac.kind == "csma" else 0.0
        at = now + (float(self._jitter_rngs[node].random()) * jitter if jitter > 0 else 0.0)
        self._bridge.command(f"send {_ns(at)} {node} {message_id} {','.join(map(str, sizes))}")
        if not self._wake.triggered:
            self._wake.succeed()

    def when_idle(self, node: int) -> simpy.Event:
        """Not offered by this backend (saturated senders are netsim's)."""
        raise NotImplementedError("when_idle: the ns-3 backend carries agents' messages only")

    # Internals ------------------------------------------------------------------------

    def _push_positions(self, t: float) -> None:
        if self._pushed_at == t:
            return
        self._pushed_at = t
        positions = (
            self._mobility.positions_at(t) if self._mobility is not None else self.positions_m
        )
        for i, (x, y) in enumerate(positions.tolist()):
            self._bridge.command(f"pos {i} {x!r} {y!r}")

    def _clock(self):
        """Advance ns-3 alongside SimPy, never past the next SimPy event."""
        env = self.env
        while True:
            # Let every process of this instant run first: their frames are handed over.
            yield env.timeout(0)
            horizon = env.peek()
            if horizon == float("inf"):
                # Nothing else will happen in SimPy until someone sends.
                self._wake = env.event()
                yield self._wake
                continue
            lines, at_ns = self._bridge.advance(_ns(horizon), self._reactive)
            self._account(lines)
            at_s = at_ns * 1e-9
            deliveries = [line for line in lines if line[0] == "rx"]
            if deliveries and at_s < horizon:
                yield env.timeout(max(at_s - env.now, 0.0))
                self._deliver(deliveries)
            else:
                if deliveries:
                    # Delivered by the horizon: at their times, before it.
                    for line in deliveries:
                        env.process(self._later(line))
                yield env.timeout(max(horizon - env.now, 0.0))

    def _later(self, line):
        yield self.env.timeout(max(int(line[1]) * 1e-9 - self.env.now, 0.0))
        self._deliver([line])

    def _deliver(self, lines) -> None:
        for _, t_ns, receiver, message_id in lines:
            m = self._messages[int(message_id)]
            self._radios[int(receiver)].receive(
                Delivery(m.sender, int(receiver), m.payload, m.size, m.sent_s, int(t_ns) * 1e-9)
            )

    def _account(self, lines) -> None:
        counts = self._counts
        for line in lines:
            kind = line[0]
            message = self._messages[int(line[3])]
            if kind == "tx":
                mpdu, duration = int(line[5]), int(line[6]) * 1e-9
                start = int(line[1]) * 1e-9
                counts["frames"] += 1
                counts["bytes_sent"] += mpdu
                self._airtime_s += duration
                self._busy.append((start, start + duration))
                if line[4] == "0":
                    counts["transmissions"] += 1
                    message.sent_s = start  # as netsim: its first frame's start
            elif kind == "rx":
                counts["receptions"] += 1
                message.delivered.add(int(line[2]))
            elif kind == "drop":
                receiver, reason = int(line[2]), line[5]
                if receiver in message.lost:
                    continue  # counted by its first lost frame
                counter = self._reasons.get(reason, "drops_sinr")
                if self._lrwpan:
                    if self._weak(message.sender, receiver):
                        counter = "drops_range"  # below the floor, whatever the state: netsim's
                elif reason == "PREAMBLE_DETECT_FAILURE" and not self._linked(
                    message.sender, receiver
                ):
                    counter = "drops_range"  # below the mean power it needs: out of range
                message.lost[receiver] = counter
            elif kind == "done":
                message.done = True
            elif kind == "giveup":
                counts["drops_mac_give_up"] += 1

    def _weak(self, sender: int, receiver: int) -> bool:
        """Whether the pair's mean power is below netsim's reception floor now."""
        reception = self._shadow._reception
        return bool(reception.power_mw[sender, receiver] < reception.rx_floor_mw)

    def _linked(self, sender: int, receiver: int) -> bool:
        """Whether the pair's mean received power passes the reception thresholds now."""
        return bool(np.isin(receiver, self._shadow.neighbours(sender)))


def _ns(t_s: float) -> int:
    return int(round(t_s * 1e9))


def _union_length(intervals: list[tuple[float, float]]) -> float:
    total, end = 0.0, -np.inf
    for a, b in sorted(intervals):
        if a > end:
            total += b - a
            end = b
        elif b > end:
            total += b - end
            end = b
    return total
