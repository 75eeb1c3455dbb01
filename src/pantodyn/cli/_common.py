"""Helpers shared by the command modules: JSON output, output folders, tables, km/h."""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from pantodyn.errors import ParameterError

KMH_PER_MS = 3.6


def kmh_to_ms(speed_kmh: float, name: str = "--speed") -> float:
    """Convert a CLI speed [km/h] to SI [m/s], rejecting non-finite or negative values."""
    if not math.isfinite(speed_kmh) or speed_kmh < 0:
        raise ParameterError(f"{name} = {speed_kmh!r}: out of range; allowed range [0, inf) [km/h]")
    return speed_kmh / KMH_PER_MS


def _jsonable(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalar
        return _jsonable(value.item())
    return value


def echo_json(data) -> None:
    """Print exactly one JSON document on stdout (NaN/inf become null)."""
    click.echo(json.dumps(_jsonable(data), indent=2))


def output_dir(path: str | None) -> Path | None:
    """Validate an ``--out`` folder before any computation (it may not exist yet)."""
    if path is None:
        return None
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out = '{path}': exists and is not a directory")
    return out


def print_table(title: str, columns: list[str], rows: list[list[str]]) -> None:
    """Print a table with rich (falls back to plain text when not on a terminal)."""
    from rich.console import Console
    from rich.table import Table

    click.echo(title)
    table = Table()
    for i, col in enumerate(columns):
        table.add_column(col, justify="left" if i == 0 else "right")
    for row in rows:
        table.add_row(*row)
    Console(width=120).print(table)
