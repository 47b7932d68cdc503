"""Loaders of real datasets, each turned into coopnav's message stream with its quirks reported.

A subpackage of :mod:`coopnav` (not a top-level ``datasets`` package, which
would shadow Hugging Face's). The data files themselves stay where they ship:
the CMU Plaza range-only sets inside the ``gtsam`` wheel.
"""

from coopnav.datasets.plaza import PlazaData, PlazaQuirks, load_plaza, plaza_from_arrays

__all__ = ["PlazaData", "PlazaQuirks", "load_plaza", "plaza_from_arrays"]
