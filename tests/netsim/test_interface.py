"""Medium and Radio satisfy the Channel and Port Protocols the agents rely on."""

import numpy as np

from netsim import Channel, Port


def test_medium_and_radio_satisfy_the_protocols(make_medium):
    _, medium = make_medium([[0.0, 0.0], [1.0, 0.0]])
    assert isinstance(medium, Channel)
    assert isinstance(medium.radio(0), Port)


def test_contention_medium_satisfies_the_protocols(medium_for):
    _, medium = medium_for({"preset": "wifi-6mbps"}, [[0.0, 0.0], [1.0, 0.0]])
    assert isinstance(medium, Channel)
    assert isinstance(medium.radio(1), Port)


def test_protocol_members_are_all_present():
    from netsim import Medium, Radio

    for name in ("positions_m", "radio", "neighbours", "graph", "airtime_s", "counts"):
        assert hasattr(Medium, name), name
    for name in ("send", "when_idle", "arrival", "take_arrived"):
        assert callable(getattr(Radio, name)), name
    assert not isinstance(np.zeros(2), Channel)
