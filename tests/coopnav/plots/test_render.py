"""coopnav.plots.render: figures become bytes in the format a path or a name asks for."""

from __future__ import annotations

import io

import pytest
from matplotlib.figure import Figure

from coopnav.errors import OutputError
from coopnav.plots.render import figure_bytes, figure_format


class FakeFigure:
    """Records how it was asked to save itself."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, int]] = []

    def savefig(self, fname: io.BytesIO, *, format: str, dpi: int) -> None:
        self.calls.append((format, dpi))
        fname.write(f"{format}@{dpi}".encode())


@pytest.mark.parametrize(("suffix", "fmt"), [(".png", "png"), (".svg", "svg"), ("pdf", "pdf"), ("", "png")])
def test_figure_bytes_uses_the_suffix_format(suffix: str, fmt: str) -> None:
    fig = FakeFigure()
    assert figure_bytes(fig, suffix, dpi=50) == f"{fmt}@50".encode()
    assert fig.calls == [(fmt, 50)]


def test_figure_bytes_renders_a_real_png() -> None:
    fig = Figure(figsize=(1, 1))
    fig.subplots().plot([0, 1], [0, 1])
    assert figure_bytes(fig, ".png", dpi=20).startswith(b"\x89PNG")


def test_an_unknown_format_is_one_line_naming_the_path_and_the_formats() -> None:
    with pytest.raises(OutputError, match=r"^cannot write a figure to out/plot\.xyz: use one of .*\.png"):
        figure_format("out/plot.xyz")


def test_an_unknown_format_name_is_refused_before_rendering() -> None:
    fig = FakeFigure()
    with pytest.raises(OutputError, match="'bmpx'"):
        figure_bytes(fig, "bmpx")
    assert fig.calls == []
