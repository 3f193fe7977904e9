"""The synthetic day/night thermal world (``tvpr synth``): a town or a valley road, its
materials' temperatures solved over days of weather, rendered as 14-bit thermal frames in
the STheReO layout.

>>> from thermal_vpr import synth
>>> summary = synth.generate("out/world", demo=True, times=["08:30", "23:15"])
"""

from ._native import generate

__all__ = ["generate"]
