"""Validation studies that run simulations and print their figures.

Unlike :mod:`analysis`, which reads results folders only, these scripts run the
simulator or the medium themselves: ``python -m studies.validate_backbone`` (the
backbone on random instances) and ``python -m studies.channel_load`` (delivery ratio
against offered load, the medium alone).
"""

__all__: list[str] = []
