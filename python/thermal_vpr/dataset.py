"""Sequence folders: the STheReO layout or the generic ``frames/`` + ``poses.csv``.

>>> from thermal_vpr import dataset
>>> seq = dataset.load_sequence("data/synth/synth_t0830")
>>> seq.files[:2], seq.positions[:2]
"""

from ._native import Sequence, load_sequence

__all__ = ["Sequence", "load_sequence"]
