"""Mapping of the wind module's generalised force onto the ROM coordinate x_c (Section 3.1).

The problem
-----------
:mod:`pantodyn.wind` computes the generalised wind force of the *physical* half-sine span
mode phi(x) = sin(pi x / L) / sin(pi xi0) of the contact wire: Q = int q(x, t) phi dx [N],
whose modal mass is M = mu int phi^2 dx = mu L / (2 sin^2(pi xi0)) (40.5 kg for the EN 50318
wire, mu = 1.35 kg/m, L = 60 m, mid-span). The paper's ROM coordinate has a much smaller
equivalent modal mass, m_c = k_c / omega_n^2 = 1.5 kg (Table 2). Applying the physical Q to
m_c would move the ROM wire M / m_c = 27 times more than the physical wire moves under the
same wind (docs/wind.md, "Caution on consistency").

The choice: keep the modal acceleration
---------------------------------------
The paper's modal equation (3) is mass-normalised: q'' + 2 zeta omega_n q' + omega_n^2 q =
Q(t), with Q the generalised force *per unit modal mass*; Eq. (4) is that equation times the
equivalent mass m_c. The ROM's x_c is therefore driven consistently by

    Q_w,ROM(t) = (m_c / M) Q_w,phys(t),        c_aero,ROM = (m_c / M) c_aero,phys,

which keeps the modal acceleration Q/M, the natural frequency (k_c/m_c = K/M), the
aerodynamic damping *ratio* c_aero / (2 M omega_n) and hence the wire displacement the wind
produces: the static deflection Q_mean / k_c of the ROM equals the physical Q_mean / K, and
the wire-only response spectrum is the physical one. What changes is only how hard that
wire motion pushes on the pantograph, and that is the ROM's own modelling statement (m_c).
The alternative - the physical force on m_c - would give a 27-times larger static deflection
(29 mm instead of 1.07 mm for a 20 m/s wind with C_L = 0.3), so it is rejected.

Assumptions: the half-sine span mode of the wind module; the contact-wire mass per length
of the EN 50318 reference catenary (preset ``en50318-2002``, graded "secondary" there)
unless given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pantodyn.errors import ParameterError

#: Preset and key from which the contact-wire mass per length is read by default.
MASS_PER_LENGTH_SOURCE = ("en50318-2002", "catenary", "contact_wire_mass_per_length")


def default_mass_per_length() -> float:
    """Contact-wire mass per length of the EN 50318 reference catenary [kg/m] (preset data)."""
    from pantodyn.presets import load_preset

    preset, section, key = MASS_PER_LENGTH_SOURCE
    return float(load_preset(preset).section(section)[key])


@dataclass(frozen=True)
class RomWindCoupling:
    """Wind load of :mod:`pantodyn.wind` mapped onto the ROM coordinate x_c (module docstring).

    Attributes
    ----------
    wind : pantodyn.wind.WindParameters
        Wind and wire aerodynamics.
    mode : pantodyn.wind.ContactWireMode
        Physical span mode (span length, measurement position).
    mass_per_length : float
        Contact-wire mass per length mu [kg/m].
    physical_modal_mass : float
        M = mu L / (2 sin^2(pi xi0)) of the half-sine span mode [kg].
    rom_modal_mass : float
        m_c of the ROM [kg].
    """

    wind: object
    mode: object
    mass_per_length: float
    physical_modal_mass: float
    rom_modal_mass: float

    @property
    def modal_mass_ratio(self) -> float:
        """m_c / M: factor from the physical generalised force to the ROM's Q_w [-]."""
        return self.rom_modal_mass / self.physical_modal_mass

    @property
    def physical_mean_force(self) -> float:
        """Q_mean = p_z int phi dx of the physical mode [N]."""
        from pantodyn.wind import mean_wind_load, uniform_load_generalised_force

        p_z, _ = mean_wind_load(self.wind)
        return float(uniform_load_generalised_force(p_z, self.mode.span_length, self.mode.measurement_position))

    @property
    def mean_force(self) -> float:
        """Steady generalised wind force on x_c, (m_c / M) Q_mean [N] (upward positive)."""
        return self.modal_mass_ratio * self.physical_mean_force

    @property
    def physical_aerodynamic_damping(self) -> float:
        """c_aero int phi^2 dx of the physical mode [N s/m]."""
        from pantodyn.wind import modal_aerodynamic_damping

        return float(modal_aerodynamic_damping(self.wind, self.mode))

    @property
    def aerodynamic_damping(self) -> float:
        """Aerodynamic damping on x_c, (m_c / M) c_aero int phi^2 dx [N s/m]; add it to c_c."""
        return self.modal_mass_ratio * self.physical_aerodynamic_damping

    def psd(self, frequency_hz) -> np.ndarray:
        """One-sided PSD of the turbulent Q_w on x_c, (m_c / M)^2 S_Q(f) [N^2/Hz].

        Parameters
        ----------
        frequency_hz : array
            Frequencies [Hz].
        """
        from pantodyn.wind import generalised_buffeting_psd

        return self.modal_mass_ratio**2 * generalised_buffeting_psd(self.wind, self.mode)(frequency_hz)

    def with_damping(self, params):
        """ROM parameters with the aerodynamic damping added to c_c (Section 3.1).

        Parameters
        ----------
        params : pantodyn.rom.ROMParameters
            Structural parameters.

        Raises
        ------
        ParameterError
            If c_c + c_aero <= 0 (galloping: the linear ROM has no stationary response).
        """
        net = params.c_c + self.aerodynamic_damping
        if not net > 0:
            raise ParameterError(
                f"net damping c_c + c_aero = {net:.4g} N s/m: out of range; allowed range (0, inf) [N s/m] "
                "(Den Hartog galloping: dC_L/dalpha + C_D < 0 makes the aerodynamic damping negative)"
            )
        return params.replace(c_c=net)

    def force_series(self, time, *, seed: int = 0, include_mean: bool = True, include_turbulence: bool = True,
                     turbulence_scale: float = 1.0) -> np.ndarray:
        """Q_w(t) on x_c sampled on ``time`` [N]: (m_c / M) (Q_mean + s Q'(t)).

        Parameters
        ----------
        time : array
            Uniform time grid [s] (at least 4 samples).
        seed : int
            Seed of the turbulent series (:func:`pantodyn.wind.generalised_wind_force`).
        include_mean, include_turbulence : bool
            Steady part, turbulent part.
        turbulence_scale : float
            Amplitude factor s >= 0 on the turbulent part only [-] (1 = the physical wind).
        """
        from pantodyn.wind import generalised_wind_force

        if not (math.isfinite(turbulence_scale) and turbulence_scale >= 0):
            raise ParameterError(f"turbulence_scale = {turbulence_scale!r}: out of range; allowed range [0, inf) [-]")
        t = np.asarray(time, dtype=float)
        out = np.zeros(t.shape)
        if include_mean:
            out += self.physical_mean_force
        if include_turbulence and turbulence_scale > 0:
            out += turbulence_scale * generalised_wind_force(t, self.wind, self.mode, seed=seed, include_mean=False)
        return self.modal_mass_ratio * out

    def wind_force(self, **kwargs):
        """Callable t [s] -> Q_w(t) [N] for :func:`pantodyn.rom.simulate` (arguments of
        :meth:`force_series`); the ROM calls it once on its whole, uniform time grid."""
        return lambda time: self.force_series(time, **kwargs)

    def to_dict(self) -> dict:
        """Scalars with unit-suffixed keys (JSON-ready)."""
        return {
            "mean_wind_speed_m_s": self.wind.mean_wind_speed,
            "turbulence_intensity": self.wind.turbulence_intensity,
            "spectrum": self.wind.spectrum,
            "vertical_spectrum": self.wind.vertical_spectrum,
            "lift_coefficient": self.wind.lift_coefficient,
            "drag_coefficient": self.wind.drag_coefficient,
            "mapping": "modal acceleration kept: Q_w,ROM = (m_c / M) Q_w,phys, c_aero,ROM = (m_c / M) c_aero,phys",
            "mass_per_length_kg_m": self.mass_per_length,
            "physical_modal_mass_kg": self.physical_modal_mass,
            "rom_modal_mass_kg": self.rom_modal_mass,
            "modal_mass_ratio": self.modal_mass_ratio,
            "physical_mean_force_N": self.physical_mean_force,
            "mean_force_N": self.mean_force,
            "physical_aerodynamic_damping_N_s_m": self.physical_aerodynamic_damping,
            "aerodynamic_damping_N_s_m": self.aerodynamic_damping,
        }


def rom_wind_coupling(params, span_length: float, wind=None, *, mass_per_length: float | None = None,
                      measurement_position: float = 0.5) -> RomWindCoupling:
    """Build the wind-to-ROM mapping for ROM parameters and a span (module docstring).

    Parameters
    ----------
    params : pantodyn.rom.ROMParameters
        ROM parameters (m_c [kg] is used; k_c, c_c go into the wind module's mode object).
    span_length : float
        Span length L [m] (the scenario's).
    wind : pantodyn.wind.WindParameters, optional
        Wind (default ``WindParameters()``: 20 m/s, I = 0.21, round wire).
    mass_per_length : float, optional
        Contact-wire mass per length mu [kg/m] (default: :func:`default_mass_per_length`).
    measurement_position : float
        xi0 where x_c is measured, in (0, 1) [-] (default mid-span).
    """
    from pantodyn.wind import ContactWireMode, WindParameters, half_sine_mode_square_integral

    wind = wind if wind is not None else WindParameters()
    mu = default_mass_per_length() if mass_per_length is None else float(mass_per_length)
    if not (math.isfinite(mu) and mu > 0):
        raise ParameterError(f"mass_per_length = {mu!r}: out of range; allowed range (0, inf) [kg/m]")
    mode = ContactWireMode.from_rom(params, span_length=span_length, measurement_position=measurement_position)
    physical_mass = mu * half_sine_mode_square_integral(mode.span_length, mode.measurement_position)
    return RomWindCoupling(wind=wind, mode=mode, mass_per_length=mu, physical_modal_mass=physical_mass,
                           rom_modal_mass=params.m_c)
