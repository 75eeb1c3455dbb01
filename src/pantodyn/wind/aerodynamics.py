"""Quasi-steady aerodynamic forces on the contact wire and their modal (ROM) values.

Framework paper Section 3.1: the wind acts on the dominant contact-wire coordinate of Eq. (4)
as Q_w(t) = (quasi-steady mean part) + (stochastic turbulent part); galloping and vortex
shedding enter as narrow-band amplification of the turbulent part near the natural frequency.

Quasi-steady model (Den Hartog 1956, Mechanical Vibrations, 4th ed., Sec. 7.7; Blevins 1990,
Flow-Induced Vibration, 2nd ed., Ch. 4; Simiu & Scanlan 1996 Ch. 6). Mean wind U inclined by
alpha above the horizontal, fluctuations u (along the mean flow) and w (normal to it), wire
moving vertically with velocity zdot (upward positive). Relative flow: speed
V ~ U + u - zdot sin(alpha), angle alpha + (w - zdot cos(alpha)) / U. Vertical force per
metre q_z = (rho/2) V^2 d C_z(alpha_rel) with C_z = C_L cos(alpha) + C_D sin(alpha) (lift
normal to the relative flow, upward positive; drag along it). Linearised:

    mean      p_z  = (rho/2) U^2 d C_z                                            [N/m]
    buffeting q_z' = (rho/2) U d [2 C_z u + C_z' w]                               [N/m]
    damping   q_z'' = -c_aero zdot,  c_aero = (rho/2) U d [2 C_z sin(alpha) + C_z' cos(alpha)]
    with C_z' = dC_z/dalpha = C_L' cos(alpha) - C_L sin(alpha) + C_D' sin(alpha) + C_D cos(alpha).

For a horizontal wind (alpha = 0) these are the textbook forms q_z' = (rho/2) U d [2 C_L u +
(C_L' + C_D) w] and c_aero = (rho/2) U d (C_L' + C_D); Den Hartog's criterion
C_L' + C_D < 0 means negative aerodynamic damping (galloping-prone). Assumptions: quasi-steady
(reduced frequency f d / U << 1, true for f < 100 Hz here), no aerodynamic admittance of the
thin wire (its d is far below the turbulence scales), u and w uncorrelated (the negative
Reynolds-stress correlation u w ~ -u*^2 is neglected), small fluctuations (second order in
u, w dropped).
"""

from __future__ import annotations

import math

import numpy as np

from pantodyn.errors import ParameterError

#: Kinematic viscosity of air at 15 C, 1 atm [m^2/s] (ISO 2533 standard atmosphere: 1.46e-5).
AIR_KINEMATIC_VISCOSITY = 1.46e-5


def quasi_steady_load(mean_wind_speed, air_density, diameter, coefficient):
    """Quasi-steady load per metre p = rho U^2 d C / 2 [N/m] (reference/standards.md).

    Parameters
    ----------
    mean_wind_speed : float or array
        Wind speed U [m/s].
    air_density : float
        Air density rho [kg/m^3].
    diameter : float
        Reference diameter d [m].
    coefficient : float or array
        Force coefficient C (lift or drag) [-].
    """
    return 0.5 * air_density * np.square(mean_wind_speed) * diameter * np.asarray(coefficient, dtype=float)


def vertical_force_coefficient(wind) -> tuple[float, float]:
    """C_z = C_L cos(alpha) + C_D sin(alpha) [-] and its slope C_z' [1/rad] (module docstring).

    Parameters
    ----------
    wind : WindParameters
        Coefficients at the angle of attack alpha [rad].
    """
    a = wind.angle_of_attack
    c, s = math.cos(a), math.sin(a)
    cz = wind.lift_coefficient * c + wind.drag_coefficient * s
    dcz = wind.lift_slope * c - wind.lift_coefficient * s + wind.drag_slope * s + wind.drag_coefficient * c
    return cz, dcz


def mean_wind_load(wind) -> tuple[float, float]:
    """Mean quasi-steady load per metre of wire, (vertical p_z, horizontal p_y) [N/m].

    p_z = q d (C_L cos(alpha) + C_D sin(alpha)) (upward positive),
    p_y = q d (C_D cos(alpha) - C_L sin(alpha)) (downwind positive), q = rho U^2 / 2.

    Parameters
    ----------
    wind : WindParameters
        Wind and wire description.
    """
    qd = wind.dynamic_pressure * wind.wire_diameter
    a = wind.angle_of_attack
    p_z = qd * (wind.lift_coefficient * math.cos(a) + wind.drag_coefficient * math.sin(a))
    p_y = qd * (wind.drag_coefficient * math.cos(a) - wind.lift_coefficient * math.sin(a))
    return p_z, p_y


def half_sine_mode(position, span_length: float, measurement_position: float = 0.5):
    """Span mode phi(x) = sin(pi x / L) / sin(pi xi0), phi = 1 at x0 = xi0 L [-].

    Parameters
    ----------
    position : array
        Position x along the span, 0 <= x <= L [m].
    span_length : float
        Span length L [m].
    measurement_position : float
        xi0 = x0 / L where the ROM coordinate x_c is measured [-].
    """
    return np.sin(np.pi * np.asarray(position, dtype=float) / span_length) / math.sin(math.pi * measurement_position)


def generalised_force(load_per_length, positions, mode_values) -> np.ndarray:
    """Generalised force Q = int p(x) phi(x) dx by the trapezoidal rule [N].

    Parameters
    ----------
    load_per_length : array, shape (n,) or (n, n_t)
        Load p at the nodes, optionally per time step along the last axis [N/m].
    positions : array, shape (n,)
        Increasing node positions [m].
    mode_values : array, shape (n,)
        Mode shape phi at the nodes [-] (normalised to 1 where the coordinate is measured).
    """
    p = np.asarray(load_per_length, dtype=float)
    phi = np.asarray(mode_values, dtype=float)
    weighted = p * (phi if p.ndim == 1 else phi[:, None])
    return np.trapezoid(weighted, np.asarray(positions, dtype=float), axis=0)


def uniform_load_generalised_force(load_per_length, span_length: float, measurement_position: float = 0.5):
    """Q of a uniform load on the half-sine mode: p 2 L / (pi sin(pi xi0)) [N].

    Parameters
    ----------
    load_per_length : float or array
        Uniform load p [N/m].
    span_length : float
        Span length L [m].
    measurement_position : float
        xi0 where phi = 1 [-].
    """
    return np.asarray(load_per_length, dtype=float) * 2.0 * span_length / (math.pi * math.sin(math.pi * measurement_position))


def half_sine_mode_square_integral(span_length: float, measurement_position: float = 0.5) -> float:
    """int_0^L phi^2 dx = L / (2 sin^2(pi xi0)) [m]: turns a damping per metre [N s/m^2] (or a
    mass per metre) into its modal value on x_c.

    Parameters
    ----------
    span_length : float
        Span length L [m].
    measurement_position : float
        xi0 where phi = 1 [-].
    """
    return span_length / (2.0 * math.sin(math.pi * measurement_position) ** 2)


def half_sine_joint_acceptance(decay_rate, span_length: float, measurement_position: float = 0.5):
    """Double integral int_0^L int_0^L phi(x) phi(x') exp(-a |x - x'|) dx dx' [m^2].

    Closed form for phi = sin(k x) / sin(pi xi0), k = pi / L (derived by integrating the
    inner integral analytically; limits: 4 L^2 / pi^2 at a = 0, L / a as a -> inf):

        J(a) = 2 / (a^2 + k^2) [a L / 2 + k^2 (1 + e^(-a L)) / (a^2 + k^2)] / sin^2(pi xi0).

    Divided by L^2 it is Davenport's (dimensional) joint acceptance of the mode; the PSD of the
    generalised force of a load with PSD S_q and coherence exp(-a dx) is S_Q = S_q J(a).

    Parameters
    ----------
    decay_rate : array
        a = C f / U [1/m].
    span_length : float
        Span length L [m].
    measurement_position : float
        xi0 where phi = 1 [-].
    """
    a = np.asarray(decay_rate, dtype=float)
    k = math.pi / span_length
    d = a**2 + k**2
    j = 2.0 / d * (0.5 * a * span_length + k**2 * (1.0 + np.exp(-a * span_length)) / d)
    return j / math.sin(math.pi * measurement_position) ** 2


def midspan_blowoff(load_per_length, span_length: float, tension: float):
    """Mid-span deflection of a taut wire under a uniform load, b = p L^2 / (8 T) [m]
    (parabolic cable; reference/standards.md, EN 50119 blow-off practice). For a reference
    only: the registration (stagger, steady arms) and the messenger are ignored.

    Parameters
    ----------
    load_per_length : float or array
        Uniform load p normal to the wire [N/m].
    span_length : float
        Span length L [m].
    tension : float
        Wire tension T [N].
    """
    return np.asarray(load_per_length, dtype=float) * span_length**2 / (8.0 * tension)


def buffeting_coefficients(wind) -> tuple[float, float]:
    """Gains (A_u, A_w) of the linearised vertical buffeting force q_z' = A_u u + A_w w
    [N s/m^2]: A_u = rho U d C_z, A_w = (rho/2) U d C_z' (module docstring). With
    ``wind.component`` = "along" (or "vertical") the other gain is set to zero.

    Parameters
    ----------
    wind : WindParameters
        Wind and wire description.
    """
    cz, dcz = vertical_force_coefficient(wind)
    rud = wind.air_density * wind.mean_wind_speed * wind.wire_diameter
    a_u = rud * cz if wind.component in ("along", "both") else 0.0
    a_w = 0.5 * rud * dcz if wind.component in ("vertical", "both") else 0.0
    return a_u, a_w


def buffeting_force_per_length(along_fluctuation, vertical_fluctuation, wind):
    """Vertical buffeting force per metre q_z' = A_u u + A_w w [N/m] (upward positive).

    Parameters
    ----------
    along_fluctuation : array
        u(t) along the mean flow [m/s].
    vertical_fluctuation : array
        w(t) normal to the mean flow, upward for a horizontal wind [m/s].
    wind : WindParameters
        Wind and wire description.
    """
    a_u, a_w = buffeting_coefficients(wind)
    return a_u * np.asarray(along_fluctuation, dtype=float) + a_w * np.asarray(vertical_fluctuation, dtype=float)


def den_hartog_parameter(wind) -> float:
    """Den Hartog parameter H = dC_L/dalpha + C_D [-]; H < 0 means galloping-prone
    (Den Hartog 1956; the criterion quoted in reference/standards.md).

    Parameters
    ----------
    wind : WindParameters
        Lift slope and drag coefficient at the angle of attack.
    """
    return wind.lift_slope + wind.drag_coefficient


def aerodynamic_damping_per_length(wind) -> float:
    """Quasi-steady aerodynamic damping per metre of the vertical motion [N s/m^2]:
    c_aero = (rho/2) U d [2 C_z sin(alpha) + C_z' cos(alpha)], = (rho/2) U d (C_L' + C_D) for a
    horizontal wind; negative when Den Hartog's criterion is met.

    Parameters
    ----------
    wind : WindParameters
        Wind and wire description.
    """
    cz, dcz = vertical_force_coefficient(wind)
    a = wind.angle_of_attack
    return 0.5 * wind.air_density * wind.mean_wind_speed * wind.wire_diameter * (
        2.0 * cz * math.sin(a) + dcz * math.cos(a)
    )


def modal_aerodynamic_damping(wind, mode) -> float:
    """Aerodynamic damping on the ROM coordinate, c_aero int phi^2 dx [N s/m]; add it to c_c.

    Parameters
    ----------
    wind : WindParameters
        Wind and wire description.
    mode : ContactWireMode
        Span length and measurement position of the mode.
    """
    return aerodynamic_damping_per_length(wind) * half_sine_mode_square_integral(
        mode.span_length, mode.measurement_position
    )


def vortex_shedding_frequency(mean_wind_speed, diameter: float, strouhal_number: float = 0.2):
    """Vortex-shedding frequency f_s = St U / d [Hz] (Blevins 1990 Ch. 3; St = 0.2 for a
    circular cylinder at 300 < Re < 2e5).

    Parameters
    ----------
    mean_wind_speed : float or array
        Wind speed U [m/s].
    diameter : float
        Diameter d [m].
    strouhal_number : float
        Strouhal number St [-].
    """
    return strouhal_number * np.asarray(mean_wind_speed, dtype=float) / diameter


def lock_in_wind_speed(natural_frequency: float, diameter: float, strouhal_number: float = 0.2) -> float:
    """Wind speed at which vortex shedding meets a natural frequency, U = f_n d / St [m/s].

    Parameters
    ----------
    natural_frequency : float
        Natural frequency f_n [Hz].
    diameter : float
        Diameter d [m].
    strouhal_number : float
        Strouhal number St [-].
    """
    return natural_frequency * diameter / strouhal_number


def reynolds_number(mean_wind_speed, diameter: float, kinematic_viscosity: float = AIR_KINEMATIC_VISCOSITY):
    """Reynolds number Re = U d / nu [-].

    Parameters
    ----------
    mean_wind_speed : float or array
        Wind speed U [m/s].
    diameter : float
        Diameter d [m].
    kinematic_viscosity : float
        nu [m^2/s].
    """
    return np.asarray(mean_wind_speed, dtype=float) * diameter / kinematic_viscosity


def admittance_ratio(frequency, modal_mass: float, modal_stiffness: float, structural_damping: float, net_damping: float):
    """Narrow-band amplification filter G(f) = H_net(f) / H_struct(f) [-] (complex).

    H(f) = 1 / (k - m w^2 + i w c) is the mechanical admittance of the mode (w = 2 pi f). A
    force Q filtered by G and applied to the mode with its structural damping c_c gives the
    same response as Q applied with the net damping c_c + c_aero. G = 1 away from resonance
    and |G(f_n)| = c_c / c_net at f_n = sqrt(k/m) / (2 pi): an amplification when the
    aerodynamic damping is negative (galloping-prone), an attenuation otherwise. This is the
    paper's "narrow-band amplification near the dominant natural frequency" (Section 3.1),
    made quantitative with the linear quasi-steady damping (assumption: linear; valid only
    while c_net > 0 - beyond, galloping grows to a limit cycle set by the nonlinear C_z(alpha)).

    Parameters
    ----------
    frequency : array
        Frequency f [Hz].
    modal_mass, modal_stiffness : float
        m_c [kg] and k_c [N/m].
    structural_damping : float
        c_c [N s/m] (>= 0; for c_c = 0 the ratio is singular at f_n).
    net_damping : float
        c_c + c_aero [N s/m] (> 0).
    """
    if not net_damping > 0:
        raise ParameterError(
            f"net_damping = {net_damping!r}: out of range; allowed range (0, inf) [N s/m] "
            "(c_c + c_aero <= 0 is galloping: no stationary linear response)"
        )
    w = 2 * np.pi * np.asarray(frequency, dtype=float)
    real = modal_stiffness - modal_mass * w**2
    return (real + 1j * w * structural_damping) / (real + 1j * w * net_damping)


def apply_admittance_ratio(force, time_step: float, modal_mass, modal_stiffness, structural_damping, net_damping):
    """Filter a force series with :func:`admittance_ratio` in the frequency domain [N].

    The filter is applied circularly (FFT); exact in steady state for the periodic series of
    :mod:`pantodyn.wind.generation`, with a wrap-around transient of a few 1 / (zeta_net w_n)
    for other records.

    Parameters
    ----------
    force : array, shape (N,)
        Force series [N] sampled at ``time_step`` [s].
    time_step : float
        dt [s].
    modal_mass, modal_stiffness, structural_damping, net_damping : float
        As for :func:`admittance_ratio` [kg, N/m, N s/m, N s/m].
    """
    q = np.asarray(force, dtype=float)
    f = np.fft.rfftfreq(q.size, time_step)
    g = admittance_ratio(f, modal_mass, modal_stiffness, structural_damping, net_damping)
    return np.fft.irfft(np.fft.rfft(q) * g, n=q.size)
