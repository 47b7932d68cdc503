"""Tests for coopnav.errors: the error hierarchy callers catch."""

from __future__ import annotations

import pytest

import coopnav
from coopnav.errors import ConfigError, CoopnavError, GeometryError, LogFormatError, MessageError


@pytest.mark.parametrize("cls", [ConfigError, MessageError, GeometryError, LogFormatError])
def test_every_error_is_a_coopnav_error(cls: type[CoopnavError]) -> None:
    assert issubclass(cls, CoopnavError)
    with pytest.raises(CoopnavError, match="boom"):
        raise cls("boom")


@pytest.mark.parametrize(("cls", "is_value_error"), [(ConfigError, True), (MessageError, True), (GeometryError, False)])
def test_value_errors(cls: type[CoopnavError], is_value_error: bool) -> None:
    assert issubclass(cls, ValueError) is is_value_error


def test_package_exports_the_errors() -> None:
    assert coopnav.ConfigError is ConfigError
    assert coopnav.GeometryError is GeometryError
    assert coopnav.MessageError is MessageError
    assert coopnav.CoopnavError is CoopnavError
    assert coopnav.LogFormatError is LogFormatError
