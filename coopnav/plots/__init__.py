"""Plots: functions that draw results on a given matplotlib ``Axes`` (no files, no figures)."""
