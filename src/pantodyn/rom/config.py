"""Build ROM parameter objects from a preset, a TOML scenario file and overrides.

A scenario file uses the names of the parameter objects::

    preset = "paper-baseline"      # optional base; "none" = everything given here
    [rom]                          # ROMParameters fields
    k_c = 1000.0
    [scenario]                     # Scenario fields
    speed = 83.33
    contact_law = "unilateral"

Precedence: preset < file < explicit overrides. Unknown sections or keys are rejected with a
"did you mean" hint; a malformed file is an error naming the file and the line.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from pantodyn.errors import ParameterError, reject_unknown
from pantodyn.presets import load_preset
from pantodyn.rom.parameters import ROMParameters, Scenario

SECTIONS = ("rom", "scenario")


def read_config(path: str | Path) -> dict[str, Any]:
    """Parse a scenario TOML file; validates its layout, not its values."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"--config = '{path}': cannot be read ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"--config = '{path}': malformed TOML ({exc})") from None
    reject_unknown("config section", data, ("preset", *SECTIONS))
    for name in SECTIONS:
        if name in data and not isinstance(data[name], dict):
            raise ParameterError(f"--config = '{path}': '{name}' must be a [{name}] section")
    return data


def build_rom_inputs(
    preset: str | None = None,
    config: dict[str, Any] | None = None,
    rom_overrides: dict[str, Any] | None = None,
    scenario_overrides: dict[str, Any] | None = None,
) -> tuple[ROMParameters, Scenario, str]:
    """Return (ROMParameters, Scenario, base preset name) from the layered inputs."""
    config = config or {}
    base = preset or config.get("preset") or "paper-baseline"
    rom_values: dict[str, Any] = {}
    scenario_values: dict[str, Any] = {}
    if base != "none":
        p = load_preset(base)
        if p.model != "rom":
            raise ParameterError(f"preset '{base}' drives the '{p.model}' model, not the reduced-order model")
        rom_values.update(p.section("rom"))
        scenario_values.update(p.sections.get("scenario", {}))
    rom_values.update(config.get("rom", {}))
    scenario_values.update(config.get("scenario", {}))
    rom_values.update({k: v for k, v in (rom_overrides or {}).items() if v is not None})
    scenario_values.update({k: v for k, v in (scenario_overrides or {}).items() if v is not None})
    return ROMParameters(**rom_values), Scenario(**scenario_values), base
