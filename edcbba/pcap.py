"""One run's frames as a classic pcap file, with their real encoded bytes.

frames.parquet holds no message contents, so the run is simulated again, traced, with
each frame's payload encoded at its start (`edcbba.trace.payload_bytes`): runs are
deterministic, so these are the frames of the stored run, and a check of their count
against frames.parquet says so.

Format: classic pcap (magic 0xa1b2c3d4, version 2.4, microsecond timestamps, link type
105 = LINKTYPE_IEEE802_11), one record per frame as sent (not per receiver), stamped
with the frame's start time. Each record is a 24-byte 802.11 data-frame header
(addressed to ff:ff:ff:ff:ff:ff, from 02:00:00:00:HH:LL with HHLL the sender id, BSSID
02:00:00:00:ff:ff, sequence number = frame index mod 4096, fragment number and the
more-fragments flag for a fragmented message), an 8-byte LLC/SNAP header with the local
experimental ethertype 0x88B5, then the frame's share of the encoded message: the whole
encoding, or with fragmentation the next ``bytes - header_bytes`` bytes of it. No
frame check sequence. The headers are pcap's, not the simulated ``header_bytes``, so a
record is 32 bytes plus the frame's payload bytes long.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from pathlib import Path

from edcbba.simulate import simulate
from edcbba.spec import RunSpec
from edcbba.trace import payload_bytes
from netsim import FrameTrace

__all__ = [
    "ETHERTYPE",
    "GLOBAL_HEADER",
    "LINKTYPE_IEEE802_11",
    "PCAP_MAGIC",
    "RECORD_HEADER",
    "Packet",
    "run_packets",
    "write_pcap",
]

PCAP_MAGIC = 0xA1B2C3D4
LINKTYPE_IEEE802_11 = 105
ETHERTYPE = 0x88B5
SNAPLEN = 65535
#: magic, version major, minor, thiszone, sigfigs, snaplen, link type.
GLOBAL_HEADER = struct.Struct("<IHHiIII")
#: seconds, microseconds, captured length, original length.
RECORD_HEADER = struct.Struct("<IIII")
_DOT11 = struct.Struct("<BBH6s6s6sH")
_SNAP = bytes((0xAA, 0xAA, 0x03, 0, 0, 0)) + ETHERTYPE.to_bytes(2, "big")
_BROADCAST = b"\xff" * 6
_BSSID = bytes((2, 0, 0, 0, 0xFF, 0xFF))
_MORE_FRAGMENTS = 0x04

Packet = tuple[float, bytes]
"""A record: the frame's start time in seconds and its bytes."""


def _address(node: int) -> bytes:
    return bytes((2, 0, 0, 0)) + (node & 0xFFFF).to_bytes(2, "big")


def _dot11(frame: int, sender: int, fragment: int, more: bool) -> bytes:
    sequence = ((frame % 4096) << 4) | (fragment & 0xF)
    flags = _MORE_FRAGMENTS if more else 0
    return _DOT11.pack(0x08, flags, 0, _BROADCAST, _address(sender), _BSSID, sequence)


def _packets(trace: FrameTrace, header_bytes: int) -> Iterator[Packet]:
    frames = trace.frames()
    encodings = trace.info()
    offsets: dict[int, tuple[int, int]] = {}  # message -> (bytes sent so far, fragments)
    for index, message, start_s, sender, size in zip(
        frames["frame"].tolist(),
        frames["message"].tolist(),
        frames["t_start_s"].tolist(),
        frames["sender"].tolist(),
        frames["bytes"].tolist(),
        strict=True,
    ):
        _, data = encodings[index]
        offset, fragment = offsets.get(message, (0, 0))
        share = data[offset : offset + max(0, size - header_bytes)]
        offsets[message] = (offset + len(share), fragment + 1)
        more = offset + len(share) < len(data)
        yield start_s, _dot11(index, sender, fragment, more) + _SNAP + share


def run_packets(spec: RunSpec) -> list[Packet]:
    """Simulate ``spec`` again, traced, and return its frames as pcap records."""
    trace = FrameTrace(spec.scenario.world.agents.count, describe=payload_bytes)
    simulate(spec, trace)
    return list(_packets(trace, spec.scenario.channel_config.header_bytes))


def _stamp(time_s: float) -> tuple[int, int]:
    """Seconds and microseconds of a time, the microseconds rounded."""
    micros = round(time_s * 1_000_000)
    return micros // 1_000_000, micros % 1_000_000


def write_pcap(path: str | Path, packets: list[Packet]) -> None:
    """Write ``packets`` to a classic pcap file at ``path``.

    Raises:
        OSError: If the file cannot be written.
    """
    parts = [GLOBAL_HEADER.pack(PCAP_MAGIC, 2, 4, 0, 0, SNAPLEN, LINKTYPE_IEEE802_11)]
    for time_s, data in packets:
        seconds, micros = _stamp(time_s)
        parts += [RECORD_HEADER.pack(seconds, micros, len(data), len(data)), data]
    Path(path).write_bytes(b"".join(parts))
