"""Wind forcing on the ROM coordinate and on finite-element nodes (paper Section 3.1).

Generalised force on the ROM coordinate x_c (paper Eq. 4, Section 3.1):

    Q_w(t) = Q_mean + Q'(t),  Q_mean = p_z int phi dx,  Q'(t) = int q_z'(x, t) phi(x) dx,

with the half-sine span mode of :class:`~pantodyn.wind.parameters.ContactWireMode`. Q'(t)
is generated directly as one Gaussian series with the PSD

    S_Q(f) = A_u^2 S_u(f) J(C_u f / U) + A_w^2 S_w(f) J(C_w f / U)            [N^2/Hz]

(A_u, A_w: buffeting gains; J: joint acceptance of the mode for the Davenport coherence,
:func:`~pantodyn.wind.aerodynamics.half_sine_joint_acceptance`), which is exact for the
linear quasi-steady load and much cheaper than integrating a generated field; the tests check
it against the integral of the field from :func:`nodal_wind_forces`.

Random streams: ``seed`` (int or None) is split with ``numpy.random.SeedSequence(seed).spawn(3)``
into independent streams for u at the nodes, w at the nodes, and Q'(t), so the ROM series and
the FE field are each reproducible and do not depend on each other.
"""

from __future__ import annotations

import math

import numpy as np

from pantodyn.errors import ParameterError
from pantodyn.wind import aerodynamics as aero
from pantodyn.wind.generation import coherent_gaussian_series, gaussian_series
from pantodyn.wind.parameters import ContactWireMode, WindParameters
from pantodyn.wind.spectra import along_wind_psd, integrate_psd, vertical_wind_psd

#: Log-spaced grid on which the target variances are integrated (with power-law tails,
#: :func:`~pantodyn.wind.spectra.integrate_psd`) [Hz].
VARIANCE_GRID_HZ = np.logspace(-6, 3, 2701)


def _streams(seed) -> list[np.random.SeedSequence]:
    if seed is not None and not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise ParameterError(f"seed = {seed!r}: must be a non-negative integer or None")
    return np.random.SeedSequence(seed).spawn(3)


def _uniform_time(time) -> tuple[np.ndarray, float]:
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size < 4 or not np.all(np.isfinite(t)):
        raise ParameterError("time: must be a 1-D array of at least 4 finite samples [s]")
    steps = np.diff(t)
    if np.any(steps <= 0) or np.ptp(steps) > 1e-6 * steps.mean():
        raise ParameterError("time: must be strictly increasing and uniformly spaced [s]")
    return t, float(steps.mean())


def generalised_buffeting_psd(wind: WindParameters, mode: ContactWireMode):
    """PSD S_Q(f) of the turbulent generalised force on x_c (module docstring) [N^2/Hz].

    Parameters
    ----------
    wind : WindParameters
        Wind and wire description.
    mode : ContactWireMode
        Span length and measurement position of the mode.

    Returns
    -------
    callable
        f [Hz] -> S_Q(f) [N^2/Hz].
    """
    a_u, a_w = aero.buffeting_coefficients(wind)
    s_u, s_w = along_wind_psd(wind), vertical_wind_psd(wind)
    u_speed = wind.mean_wind_speed
    length, xi0 = mode.span_length, mode.measurement_position

    def psd(f):
        f = np.asarray(f, dtype=float)
        if u_speed == 0:
            return np.zeros_like(f)
        out = np.zeros_like(f)
        if a_u != 0:
            out += a_u**2 * s_u(f) * aero.half_sine_joint_acceptance(wind.coherence_decay_along * np.abs(f) / u_speed, length, xi0)
        if a_w != 0:
            out += a_w**2 * s_w(f) * aero.half_sine_joint_acceptance(wind.coherence_decay_vertical * np.abs(f) / u_speed, length, xi0)
        return out

    return psd


def net_modal_damping(wind: WindParameters, mode: ContactWireMode) -> float:
    """Net damping of x_c, c_c + c_aero int phi^2 dx [N s/m]; <= 0 means galloping.

    Parameters
    ----------
    wind : WindParameters
        Wind description.
    mode : ContactWireMode
        Mode description (structural c_c, span, measurement position).
    """
    return mode.modal_damping + aero.modal_aerodynamic_damping(wind, mode)


def generalised_wind_force(
    time,
    wind: WindParameters | None = None,
    mode: ContactWireMode | None = None,
    *,
    seed: int | None = 0,
    include_mean: bool = True,
    include_turbulence: bool = True,
    net_damping_filter: bool = False,
) -> np.ndarray:
    """Q_w(t) on the ROM coordinate x_c, sampled on the ROM's time grid [N] (upward positive).

    Pass the result as the ROM's ``wind_force`` array. Steady-only: ``include_turbulence=False``;
    turbulence-only: ``include_mean=False``.

    Parameters
    ----------
    time : array, shape (N,)
        Uniform time grid [s] (N >= 4).
    wind : WindParameters, optional
        Wind description (defaults: ``WindParameters()``).
    mode : ContactWireMode, optional
        Mode description (defaults: ``ContactWireMode()``).
    seed : int or None
        Seed of the turbulent part (module docstring).
    include_mean, include_turbulence : bool
        Which parts of Q_w to include.
    net_damping_filter : bool
        Filter the turbulent part with :func:`~pantodyn.wind.aerodynamics.admittance_ratio`
        so that a ROM run with the structural c_c alone responds as with c_c + c_aero. Use
        either this filter or add :func:`~pantodyn.wind.aerodynamics.modal_aerodynamic_damping`
        to c_c, never both.
    """
    wind = wind or WindParameters()
    mode = mode or ContactWireMode()
    t, dt = _uniform_time(time)
    streams = _streams(seed)
    out = np.zeros(t.size)
    if include_mean:
        p_z, _ = aero.mean_wind_load(wind)
        out += float(aero.uniform_load_generalised_force(p_z, mode.span_length, mode.measurement_position))
    if include_turbulence:
        q = gaussian_series(generalised_buffeting_psd(wind, mode), t.size, dt, seed=streams[2])
        if net_damping_filter:
            q = aero.apply_admittance_ratio(
                q, dt, mode.modal_mass, mode.modal_stiffness, mode.modal_damping, net_modal_damping(wind, mode)
            )
        out += q
    return out


def tributary_lengths(node_positions) -> np.ndarray:
    """Length of wire each node carries: half the distance to each neighbour [m].

    Parameters
    ----------
    node_positions : array, shape (n,)
        Node positions along the wire, any order, n >= 2 [m].
    """
    x = np.asarray(node_positions, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ParameterError("node_positions: need at least 2 nodes [m]")
    order = np.argsort(x, kind="stable")
    xs = x[order]
    half = 0.5 * np.diff(xs)
    lengths_sorted = np.concatenate([half, [0.0]]) + np.concatenate([[0.0], half])
    out = np.empty_like(x)
    out[order] = lengths_sorted
    return out


def nodal_wind_forces(
    node_positions,
    n_samples: int,
    time_step: float,
    wind: WindParameters | None = None,
    *,
    lengths=None,
    seed: int | None = 0,
    include_mean: bool = True,
    include_turbulence: bool = True,
) -> np.ndarray:
    """Vertical wind forces on finite-element nodes of the contact wire [N], shape (n, N).

    F_i(t) = (p_z + A_u u(x_i, t) + A_w w(x_i, t)) l_i, with u and w generated at the nodes
    with their spectra and Davenport coherence along the wire
    (:func:`~pantodyn.wind.generation.coherent_gaussian_series`; cost O(n N log N)).

    Parameters
    ----------
    node_positions : array, shape (n,)
        Node positions along the wire [m].
    n_samples : int
        Number of time samples N [-].
    time_step : float
        dt [s].
    wind : WindParameters, optional
        Wind description (defaults: ``WindParameters()``).
    lengths : array, shape (n,), optional
        Tributary length of each node [m] (default: :func:`tributary_lengths`).
    seed : int or None
        Seed (module docstring).
    include_mean, include_turbulence : bool
        Which parts to include.
    """
    wind = wind or WindParameters()
    x = np.asarray(node_positions, dtype=float)
    ell = tributary_lengths(x) if lengths is None else np.asarray(lengths, dtype=float)
    if ell.shape != x.shape:
        raise ParameterError("lengths: must have one value per node [m]")
    streams = _streams(seed)
    load = np.zeros((x.size, n_samples))
    if include_mean:
        load += aero.mean_wind_load(wind)[0]
    if include_turbulence and wind.mean_wind_speed > 0:
        a_u, a_w = aero.buffeting_coefficients(wind)
        common = dict(mean_wind_speed=wind.mean_wind_speed)
        if a_u != 0:
            load += a_u * coherent_gaussian_series(
                along_wind_psd(wind), x, n_samples, time_step,
                coherence_decay=wind.coherence_decay_along, seed=streams[0], **common,
            )
        if a_w != 0:
            load += a_w * coherent_gaussian_series(
                vertical_wind_psd(wind), x, n_samples, time_step,
                coherence_decay=wind.coherence_decay_vertical, seed=streams[1], **common,
            )
    return load * ell[:, None]


def wire_response_sd(wind: WindParameters, mode: ContactWireMode) -> float:
    """SD of x_c of the wire mode alone (no pantograph) under Q'(t), with net damping [m]:
    sigma_x^2 = int S_Q |H_net|^2 df, H_net = 1 / (k_c - m_c w^2 + i w (c_c + c_aero)).
    NaN when the net damping is <= 0 (galloping).

    Parameters
    ----------
    wind : WindParameters
        Wind description.
    mode : ContactWireMode
        Mode description.
    """
    c_net = net_modal_damping(wind, mode)
    if c_net <= 0:
        return math.nan
    fn = mode.natural_frequency
    zeta = c_net / (2 * math.sqrt(mode.modal_stiffness * mode.modal_mass))
    band = fn * (1 + zeta * np.linspace(-30, 30, 1201))
    f = np.unique(np.concatenate([VARIANCE_GRID_HZ, band[band > 0]]))
    w = 2 * np.pi * f
    h2 = 1.0 / ((mode.modal_stiffness - mode.modal_mass * w**2) ** 2 + (w * c_net) ** 2)
    return math.sqrt(max(integrate_psd(f, generalised_buffeting_psd(wind, mode)(f) * h2), 0.0))
