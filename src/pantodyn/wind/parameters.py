"""Parameter objects of the wind module: the wind and the wire (:class:`WindParameters`) and
the dominant contact-wire mode the wind acts on (:class:`ContactWireMode`).

Every default names its source; values no source gives are marked *assumption*.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import Field

from pantodyn.errors import ParameterError, did_you_mean
from pantodyn.parameters import ParameterSet, quantity

#: Along-wind (u) spectra by name (see :mod:`pantodyn.wind.spectra`).
ALONG_WIND_SPECTRA = ("kaimal", "von_karman", "davenport")
#: Vertical (w) spectra by name (see :mod:`pantodyn.wind.spectra`).
VERTICAL_SPECTRA = ("kaimal", "von_karman", "panofsky")
#: Which turbulence components drive the buffeting force.
COMPONENTS = ("along", "vertical", "both")

_CHOICES = {
    "spectrum": ALONG_WIND_SPECTRA,
    "vertical_spectrum": VERTICAL_SPECTRA,
    "component": COMPONENTS,
}


def _check_choice(name: str, value: Any, allowed: tuple[str, ...]) -> None:
    if not isinstance(value, str) or value not in allowed:
        hint = did_you_mean(str(value), allowed)
        raise ParameterError(f"{name} = {value!r}: unknown value{hint}; allowed: {', '.join(allowed)}")


class WindParameters(ParameterSet):
    """Mean wind, turbulence and aerodynamic properties of the contact wire.

    Geometry and sign conventions: the mean wind of speed ``mean_wind_speed`` blows in the
    vertical plane normal to the wire, inclined by ``angle_of_attack`` above the horizontal
    (0 = horizontal wind). ``mean_wind_speed`` is the component *normal to the wire* (for a
    yawed wind use U cos(yaw), the cosine rule of EN 50119 / EN 1991-1-4 practice). The
    turbulence components are u (along the mean flow) and w (normal to the mean flow, in the
    vertical plane; upward positive for a horizontal wind). Lift is normal to the relative
    flow and positive upward, drag along it; the vertical displacement of the wire is positive
    upward, as the ROM coordinate x_c (paper Eq. 4: the pantograph pushes the wire up).

    ``lift_coefficient``, ``drag_coefficient``, ``lift_slope`` and ``drag_slope`` are the
    quasi-steady coefficients *at* ``angle_of_attack`` (as read from a static wind-tunnel
    polar of the wire section), all based on ``wire_diameter``.
    """

    mean_wind_speed: float = quantity(
        20.0, unit="m/s", ge=0,
        description="Mean wind speed U normal to the wire at the wire height (assumption: a "
        "strong wind for demonstration, not a design value)",
    )
    air_density: float = quantity(
        1.225, unit="kg/m^3", gt=0, le=2.0,
        description="Air density rho (ISO 2533 standard atmosphere, 15 C at sea level; "
        "reference/standards.md)",
    )
    wire_diameter: float = quantity(
        0.01236, unit="m", gt=0, le=0.1,
        description="Reference diameter d of the contact wire: the round-wire equivalent "
        "sqrt(4 A / pi) of the 120 mm^2 section of an AC-120 wire (assumption; the grooved "
        "EN 50149 profile is about 13 mm wide, recollection)",
    )
    drag_coefficient: float = quantity(
        1.2, unit="-", ge=0, le=5.0,
        description="Drag coefficient C_D (about 1.2 for a round wire; reference/standards.md, "
        "Blevins 1990 subcritical cylinder)",
    )
    lift_coefficient: float = quantity(
        0.0, unit="-", ge=-5.0, le=5.0,
        description="Mean lift coefficient C_L (0 for a symmetric round section; assumption for "
        "a new grooved wire)",
    )
    lift_slope: float = quantity(
        0.0, unit="1/rad", ge=-100.0, le=100.0,
        description="Lift slope dC_L/dalpha at the angle of attack (0 for a round section; "
        "negative values near 7-14 deg were measured on worn wires, Scanlon & Stickland 2001)",
    )
    drag_slope: float = quantity(
        0.0, unit="1/rad", ge=-100.0, le=100.0,
        description="Drag slope dC_D/dalpha at the angle of attack (enters only for an inclined "
        "mean wind, angle_of_attack != 0)",
    )
    angle_of_attack: float = quantity(
        0.0, unit="rad", ge=-math.pi / 2, le=math.pi / 2,
        description="Inclination alpha of the mean wind above the horizontal (0 = horizontal)",
    )
    turbulence_intensity: float = quantity(
        0.21, unit="-", gt=0, lt=1,
        description="Along-wind turbulence intensity I = sigma_u / U (EN 1991-1-4 Eq. 4.7 gives "
        "1 / ln(z / z0) = 0.21 for the default height and roughness)",
    )
    vertical_turbulence_ratio: float = quantity(
        0.5, unit="-", gt=0, le=2.0,
        description="sigma_w / sigma_u (0.5: IEC 61400-1:2005 Annex B Table B.1; Kaimal et al. "
        "1972 surface layer)",
    )
    height: float = quantity(
        5.5, unit="m", gt=0, le=200.0,
        description="Height z of the contact wire above flat ground (assumption: a typical "
        "nominal contact-wire height of 5.0-5.75 m, EN 50119 practice, recollection)",
    )
    roughness_length: float = quantity(
        0.05, unit="m", gt=0, le=2.0,
        description="Aerodynamic roughness length z0 (0.05 m: EN 1991-1-4 Table 4.1 terrain "
        "category II, open country)",
    )
    spectrum: str = Field(
        "kaimal",
        description="Along-wind (u) spectrum: kaimal (EN 1991-1-4 Annex B), von_karman, davenport",
    )
    vertical_spectrum: str = Field(
        "panofsky",
        description="Vertical (w) spectrum: kaimal, von_karman, panofsky (the catenary "
        "literature pairs Davenport u with Panofsky w, reference/standards.md)",
    )
    component: str = Field(
        "both", description="Turbulence components in the buffeting force: along, vertical or both"
    )
    coherence_decay_along: float = quantity(
        16.0, unit="-", gt=0, le=100.0,
        description="Davenport decay constant C of the u coherence exp(-C f dx / U) for a "
        "horizontal separation normal to the wind (C_y = 16, Simiu & Scanlan 1996 Sec. 2.3, "
        "recollection)",
    )
    coherence_decay_vertical: float = quantity(
        16.0, unit="-", gt=0, le=100.0,
        description="Davenport decay constant of the w coherence along the wire (assumption: as "
        "for u, since for a separation along the wire both u and w are transverse components "
        "of isotropic turbulence)",
    )
    strouhal_number: float = quantity(
        0.2, unit="-", gt=0, le=1.0,
        description="Strouhal number St of vortex shedding (0.2: circular cylinder, "
        "300 < Re < 2e5, Blevins 1990 Ch. 3)",
    )

    def __init__(self, **data: Any) -> None:
        for name, allowed in _CHOICES.items():
            if name in data:
                _check_choice(name, data[name], allowed)
        super().__init__(**data)
        if self.height <= self.roughness_length:
            raise ParameterError(
                f"height = {self.height!r}: out of range; allowed range "
                f"({self.roughness_length:g}, 200] [m] (above the roughness length z0)"
            )

    @property
    def along_wind_std(self) -> float:
        """Standard deviation sigma_u = I U of the along-wind turbulence [m/s]."""
        return self.turbulence_intensity * self.mean_wind_speed

    @property
    def vertical_wind_std(self) -> float:
        """Standard deviation sigma_w of the vertical turbulence [m/s]."""
        return self.vertical_turbulence_ratio * self.along_wind_std

    @property
    def dynamic_pressure(self) -> float:
        """Mean dynamic pressure q = rho U^2 / 2 [Pa]."""
        return 0.5 * self.air_density * self.mean_wind_speed**2


class ContactWireMode(ParameterSet):
    """Dominant contact-wire mode that the ROM coordinate x_c represents (paper Eq. 4).

    Mode shape (assumption): the half-sine of one span between two supports,
    phi(x) = sin(pi x / L) / sin(pi xi0), normalised so that phi = 1 at the point
    x0 = xi0 L where the ROM coordinate x_c is measured (default mid-span). With this
    normalisation the generalised force Q = int p phi dx [N] and the modal damping
    int c phi^2 dx [N s/m] act on x_c itself, in the units of Eq. (4).

    The modal mass and stiffness are the ROM's m_c and k_c; they are only used for the
    narrow-band (admittance) amplification and the wire-only response. Note that the modal
    mass of a physical half-sine span mode is mu L / (2 sin^2(pi xi0)) (about 40 kg for
    1.35 kg/m and 60 m); if the ROM's m_c is much smaller, the ROM's x_c is not this mode and
    the generalised force should be rescaled by the user (see docs/wind.md).
    """

    span_length: float = quantity(
        60.0, unit="m", gt=0, le=200.0,
        description="Span length L (60 m: EN 50318 reference catenary, reference/en50318_2002.toml, "
        "secondary)",
    )
    tension: float = quantity(
        20000.0, unit="N", gt=0,
        description="Contact-wire tension T, for the blow-off (20 kN: EN 50318 reference "
        "catenary, secondary)",
    )
    measurement_position: float = quantity(
        0.5, unit="-", gt=0, lt=1,
        description="Position xi0 = x0 / L in the span where x_c is measured and phi = 1",
    )
    modal_mass: float = quantity(
        1.5, unit="kg", gt=0,
        description="Modal mass m_c (k_c / omega_n^2 = 1200 / 28.28^2 from the paper's Table 1-2 "
        "baseline)",
    )
    modal_stiffness: float = quantity(
        1200.0, unit="N/m", gt=0, description="Modal stiffness k_c (paper Table 2 baseline)"
    )
    modal_damping: float = quantity(
        0.42, unit="N s/m", ge=0,
        description="Structural modal damping c_c (assumption: 2 zeta sqrt(k_c m_c) with "
        "zeta = 0.005, the EN 50318 reference modal damping ratio; the paper gives none)",
    )

    @classmethod
    def from_rom(cls, params, **geometry: Any) -> "ContactWireMode":
        """Mode with the modal mass, stiffness and damping of ROM parameters.

        Parameters
        ----------
        params : pantodyn.rom.ROMParameters
            Anything with attributes ``m_c`` [kg], ``k_c`` [N/m], ``c_c`` [N s/m].
        **geometry
            ``span_length`` [m], ``tension`` [N], ``measurement_position`` [-].
        """
        return cls(modal_mass=params.m_c, modal_stiffness=params.k_c, modal_damping=params.c_c, **geometry)

    @property
    def natural_frequency(self) -> float:
        """Undamped natural frequency f_n = sqrt(k_c / m_c) / (2 pi) [Hz]."""
        return math.sqrt(self.modal_stiffness / self.modal_mass) / (2 * math.pi)
