"""The coopnav error hierarchy.

Every error a user can cause is a :class:`CoopnavError`; its message names the
offending value and says how to fix it, in one line. The CLI turns these into a
one-line message and a non-zero exit code; the library never prints or exits.
"""

from __future__ import annotations


class CoopnavError(Exception):
    """Base class of every error coopnav raises on purpose."""


class ConfigError(CoopnavError, ValueError):
    """A configuration value (dataclass field, CLI option, TOML key) is invalid."""


class MessageError(CoopnavError, ValueError):
    """A message record holds a value no sensor could produce (NaN, negative range)."""


class GeometryError(CoopnavError):
    """The test-point geometry cannot determine a correction (coincident or collinear TPs)."""


class OutputError(CoopnavError):
    """An output cannot be written (unwritable path, unsupported file format)."""


class EstimatorError(CoopnavError):
    """An estimator cannot answer the question asked (e.g. a time outside its window)."""


class LogFormatError(CoopnavError):
    """A mission log or data file is malformed or uses an unsupported layout."""


class TrajectoryError(CoopnavError, ValueError):
    """A track's arrays do not fit together, or a track cannot be scored against another."""


class CodecError(CoopnavError, ValueError):
    """A record does not fit a modem frame's fields, or a frame cannot be decoded."""
