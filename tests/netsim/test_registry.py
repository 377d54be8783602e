"""Every model name the configuration accepts has a model class, and vice versa."""

import pytest

from netsim import config
from netsim.loss import LOSSES, LossModel
from netsim.mac import MACS, Mac
from netsim.phy import FADINGS, PATH_LOSSES, Fading
from netsim.reception import RECEPTIONS, Reception


@pytest.mark.parametrize(
    ("names", "registry", "base"),
    [
        (config.LOSS_MODELS, LOSSES, LossModel),
        (config.MAC_KINDS, MACS, Mac),
        (config.RECEPTION_MODELS, RECEPTIONS, Reception),
        (config.FADING_MODELS, FADINGS, Fading),
        (config.PATH_LOSS_MODELS, PATH_LOSSES, None),
    ],
)
def test_allowed_names_and_registered_models_are_the_same(names, registry, base):
    assert set(names) == set(registry)
    assert len(names) == len(set(names))
    for model in registry.values():
        if base is None:
            assert callable(model)
        else:
            assert isinstance(model, type) and issubclass(model, base)


def test_unregistered_name_is_rejected_with_the_registered_ones_listed():
    with pytest.raises(config.ChannelConfigError, match="allowed: " + ", ".join(MACS)):
        config.MacConfig(kind="tdma")
