"""Measurement models, each written once as pure functions with Jacobians."""

from coopnav.models.range import horizontal_range, slant_range

__all__ = ["horizontal_range", "slant_range"]
