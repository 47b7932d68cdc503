"""Whole jobs built from the library's parts: offline smoothing of a mission log."""
