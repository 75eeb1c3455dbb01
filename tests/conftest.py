import pytest

from pantodyn.presets import load_preset
from pantodyn.rom import ROMParameters, Scenario


@pytest.fixture(scope="session")
def baseline():
    """Paper-baseline ROM parameters and scenario from the shipped preset."""
    preset = load_preset("paper-baseline")
    return ROMParameters(**preset.section("rom")), Scenario(**preset.section("scenario"))
