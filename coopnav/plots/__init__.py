"""Plots, the only part of coopnav that imports matplotlib.

Functions draw on a given ``Axes``, a few assemble them into a ``Figure``, and
:mod:`coopnav.plots.render` turns a figure into bytes; writing those bytes to a
file is :mod:`coopnav.io.atomic`'s job.
"""
