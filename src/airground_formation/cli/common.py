"""Helpers shared by several commands: figure names, paths, number formats."""

import os
from typing import Optional

from airground_formation.errors import AirGroundError

PLOT_FORMATS = (".png", ".pdf", ".svg")


def check_plot_path(path: Optional[str]) -> None:
    """Refuse a figure name matplotlib would not write, before any long work."""
    if path and os.path.splitext(path)[1].lower() not in PLOT_FORMATS:
        raise AirGroundError("--plot {}: the file name must end in {}".format(
            path, ", ".join(PLOT_FORMATS)))


def display_path(path: str) -> str:
    """A path relative to the working directory when it lies below it."""
    rel = os.path.relpath(os.path.realpath(path))
    return path if rel.startswith("..") else rel


def seconds_or_dash(v) -> str:
    return "-" if v is None else "{:.2f} s".format(v)
