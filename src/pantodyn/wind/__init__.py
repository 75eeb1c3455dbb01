"""Wind on the contact wire (framework paper Section 3.1): spectra, turbulence generation,
quasi-steady aerodynamic forces, aerodynamic damping and the generalised force Q_w(t) on the
reduced-order coordinate x_c of Eq. (4).

Layers (CONTRIBUTING.md):

1. pure functions: :mod:`~pantodyn.wind.spectra` (Kaimal, von Karman, Davenport along-wind;
   Kaimal, von Karman, Panofsky vertical; length scales), :mod:`~pantodyn.wind.generation`
   (FFT spectral representation, single point and coherent along a line),
   :mod:`~pantodyn.wind.aerodynamics` (mean load, buffeting, Den Hartog, aerodynamic damping,
   vortex shedding, admittance filter, mode integrals);
2. parameter objects: :class:`WindParameters`, :class:`ContactWireMode`;
3. orchestrator: :func:`wind_load` -> :class:`WindLoad` (``summary()``, ``to_netcdf()``,
   ``plot()``, ``wind_force()``) in :mod:`~pantodyn.wind.result`; :func:`generalised_wind_force` samples Q_w on a ROM time
   grid, :func:`nodal_wind_forces` gives nodal forces for the finite-element wire.

See docs/wind.md for the model, formulas, sources and assumptions.
"""

from pantodyn.wind.aerodynamics import (
    admittance_ratio,
    aerodynamic_damping_per_length,
    apply_admittance_ratio,
    buffeting_coefficients,
    buffeting_force_per_length,
    den_hartog_parameter,
    generalised_force,
    half_sine_joint_acceptance,
    half_sine_mode,
    half_sine_mode_square_integral,
    lock_in_wind_speed,
    mean_wind_load,
    midspan_blowoff,
    modal_aerodynamic_damping,
    quasi_steady_load,
    reynolds_number,
    uniform_load_generalised_force,
    vertical_force_coefficient,
    vortex_shedding_frequency,
)
from pantodyn.wind.generation import (
    coherent_gaussian_series,
    gaussian_series,
    markov_chain_coefficients,
    rfft_frequencies,
)
from pantodyn.wind.forcing import (
    generalised_buffeting_psd,
    generalised_wind_force,
    net_modal_damping,
    nodal_wind_forces,
    tributary_lengths,
    wire_response_sd,
)
from pantodyn.wind.result import WindLoad, wind_load
from pantodyn.wind.parameters import (
    ALONG_WIND_SPECTRA,
    COMPONENTS,
    VERTICAL_SPECTRA,
    ContactWireMode,
    WindParameters,
)
from pantodyn.wind.spectra import (
    ALONG_WIND_SPECTRUM_FUNCTIONS,
    VERTICAL_SPECTRUM_FUNCTIONS,
    along_wind_psd,
    davenport_spectrum,
    en1991_length_scale,
    en1991_turbulence_intensity,
    integrate_psd,
    kaimal_spectrum,
    kaimal_vertical_spectrum,
    log_law_speed_ratio,
    panofsky_vertical_spectrum,
    vertical_length_scale,
    vertical_wind_psd,
    von_karman_spectrum,
    von_karman_vertical_spectrum,
)

__all__ = [name for name in dir() if not name.startswith("_")]
