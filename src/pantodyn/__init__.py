"""pantodyn: pantograph-catenary dynamics and condition diagnostics of overhead contact lines.

The reduced-order model of the framework paper (two coordinates, Eqs. 4-8) lives in
:mod:`pantodyn.rom`, the finite-element reference model in :mod:`pantodyn.catenary`, the
wind, degradation, thermal and reliability models in their own modules, and the shared
contact-force indicators in :mod:`pantodyn.indicators`.
"""

from importlib.metadata import PackageNotFoundError, version

from pantodyn.errors import ParameterError
from pantodyn.indicators import ContactForceIndicators, contact_force_indicators
from pantodyn.presets import available_presets, load_preset

try:
    __version__ = version("pantodyn")
except PackageNotFoundError:  # pragma: no cover - source tree without installation
    __version__ = "0+unknown"

__all__ = [
    "ParameterError",
    "ContactForceIndicators",
    "contact_force_indicators",
    "available_presets",
    "load_preset",
    "__version__",
]
