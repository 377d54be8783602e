"""Whether ns-3 3.37 and a compiler are here: the tests that run ns-3 skip, with why."""

from __future__ import annotations

import functools

import pytest


@functools.cache
def ns3_missing() -> str | None:
    """None when the ns-3 bridge builds (or is built), else the reason it does not."""
    from netsim.ns3 import Ns3Unavailable, bridge_binary

    try:
        bridge_binary()
    except Ns3Unavailable as exc:
        return str(exc)
    return None


needs_ns3 = pytest.mark.skipif(ns3_missing() is not None, reason=f"ns-3 absent: {ns3_missing()}")
