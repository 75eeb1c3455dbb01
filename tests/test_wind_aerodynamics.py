"""Quasi-steady wind forces, Den Hartog, aerodynamic damping, mode integrals, input errors."""

import math

import numpy as np
import pytest

from pantodyn.errors import ParameterError
from pantodyn.wind import (
    ContactWireMode,
    WindParameters,
    admittance_ratio,
    aerodynamic_damping_per_length,
    apply_admittance_ratio,
    buffeting_coefficients,
    den_hartog_parameter,
    generalised_force,
    generalised_wind_force,
    half_sine_joint_acceptance,
    half_sine_mode,
    half_sine_mode_square_integral,
    mean_wind_load,
    midspan_blowoff,
    modal_aerodynamic_damping,
    quasi_steady_load,
    uniform_load_generalised_force,
    vortex_shedding_frequency,
    wind_load,
)


def test_quasi_steady_load_hand_formula():
    # p = rho U^2 d C / 2 = 0.5 x 1.225 x 25^2 x 0.012 x 1.2 = 5.5125 N/m (by hand)
    assert quasi_steady_load(25.0, 1.225, 0.012, 1.2) == pytest.approx(5.5125, rel=1e-12)
    wind = WindParameters(mean_wind_speed=25.0, wire_diameter=0.012, lift_coefficient=0.3)
    p_z, p_y = mean_wind_load(wind)
    assert p_y == pytest.approx(5.5125, rel=1e-12)
    assert p_z == pytest.approx(1.378125, rel=1e-12)  # same with C_L = 0.3
    # blow-off b = p L^2 / (8 T) = 5.5125 x 3600 / 160000 = 0.124031 m
    assert midspan_blowoff(5.5125, 60.0, 20000.0) == pytest.approx(0.12403125, rel=1e-12)
    # generalised force of a uniform load on the half-sine with phi(L/2) = 1: p 2 L / pi
    assert uniform_load_generalised_force(p_z, 60.0) == pytest.approx(p_z * 120.0 / math.pi, rel=1e-12)


def test_inclined_wind_mean_load_rotates_lift_and_drag():
    # flow at alpha above horizontal: drag has a vertical part C_D sin(alpha), lift a
    # horizontal part -C_L sin(alpha); alpha = 30 deg, C_L = 0.2, C_D = 1.0, q d = 1 N/m
    d = 1.0 / (0.5 * 1.225 * 10.0**2)
    wind = WindParameters(mean_wind_speed=10.0, wire_diameter=d, drag_coefficient=1.0, lift_coefficient=0.2, angle_of_attack=math.pi / 6)
    p_z, p_y = mean_wind_load(wind)
    assert p_z == pytest.approx(0.2 * math.sqrt(3) / 2 + 0.5, rel=1e-12)
    assert p_y == pytest.approx(math.sqrt(3) / 2 - 0.1, rel=1e-12)


def test_mode_integrals_against_quadrature():
    length, xi0 = 55.0, 0.3
    x = np.linspace(0.0, length, 20001)
    phi = half_sine_mode(x, length, xi0)
    assert half_sine_mode(xi0 * length, length, xi0) == pytest.approx(1.0, rel=1e-12)
    # trapezoid with 20000 intervals: relative error ~ (pi h / L)^2 / 12 < 1e-8
    assert generalised_force(np.full(x.size, 2.0), x, phi) == pytest.approx(
        float(uniform_load_generalised_force(2.0, length, xi0)), rel=1e-8
    )
    assert np.trapezoid(phi**2, x) == pytest.approx(half_sine_mode_square_integral(length, xi0), rel=1e-8)


@pytest.mark.parametrize("a", [0.0, 1e-3, 0.05, 0.4, 3.0])
def test_joint_acceptance_closed_form(a):
    # independent check of the derived closed form by Gauss-Legendre quadrature of the double
    # integral, split at the kink x = x' (600 nodes per triangle side: error < 1e-9)
    length, xi0 = 60.0, 0.5
    g, w = np.polynomial.legendre.leggauss(600)
    x = 0.5 * length * (g + 1)
    wx = 0.5 * length * w
    total = 0.0
    for xi, wi in zip(x, wx):  # inner integral over x' in [0, x] analytically split
        t = 0.5 * xi * (g + 1)
        inner = np.sum(0.5 * xi * w * np.sin(np.pi * t / length) * np.exp(-a * (xi - t)))
        total += 2 * wi * np.sin(np.pi * xi / length) * inner
    assert float(half_sine_joint_acceptance(a, length, xi0)) == pytest.approx(total, rel=1e-8)
    if a == 0.0:
        assert total == pytest.approx(4 * length**2 / math.pi**2, rel=1e-10)  # (int phi)^2


def _vertical_force(wind, u, w, zdot, polar):
    """Nonlinear quasi-steady vertical force per metre from first principles [N/m]:
    relative velocity vector, flow angle, lift normal to it (rotated +90 deg), drag along it."""
    alpha0 = wind.angle_of_attack
    e_flow = np.array([math.cos(alpha0), math.sin(alpha0)])
    e_norm = np.array([-math.sin(alpha0), math.cos(alpha0)])
    v = (wind.mean_wind_speed + u) * e_flow + w * e_norm - np.array([0.0, zdot])
    speed2 = v @ v
    angle = math.atan2(v[1], v[0])
    c_l, c_d = polar(angle)
    lift_dir = np.array([-math.sin(angle), math.cos(angle)])
    drag_dir = np.array([math.cos(angle), math.sin(angle)])
    force = 0.5 * wind.air_density * speed2 * wind.wire_diameter * (c_l * lift_dir + c_d * drag_dir)
    return force[1]


@pytest.mark.parametrize("alpha", [0.0, 0.2, -0.4])
def test_linearised_gains_and_damping_match_the_nonlinear_force(alpha):
    # buffeting gains A_u, A_w and c_aero are derivatives of the nonlinear quasi-steady force;
    # central differences with step 1e-4 m/s have truncation error ~1e-8 relative
    wind = WindParameters(mean_wind_speed=15.0, lift_coefficient=0.3, drag_coefficient=1.1, lift_slope=-2.5, drag_slope=0.7, angle_of_attack=alpha)

    def polar(angle):  # linear polar about alpha with the given slopes
        return wind.lift_coefficient + wind.lift_slope * (angle - alpha), wind.drag_coefficient + wind.drag_slope * (angle - alpha)

    h = 1e-4
    d_u = (_vertical_force(wind, h, 0, 0, polar) - _vertical_force(wind, -h, 0, 0, polar)) / (2 * h)
    d_w = (_vertical_force(wind, 0, h, 0, polar) - _vertical_force(wind, 0, -h, 0, polar)) / (2 * h)
    d_z = (_vertical_force(wind, 0, 0, h, polar) - _vertical_force(wind, 0, 0, -h, polar)) / (2 * h)
    a_u, a_w = buffeting_coefficients(wind)
    assert a_u == pytest.approx(d_u, rel=1e-6, abs=1e-10)
    assert a_w == pytest.approx(d_w, rel=1e-6)
    assert aerodynamic_damping_per_length(wind) == pytest.approx(-d_z, rel=1e-6)
    assert mean_wind_load(wind)[0] == pytest.approx(_vertical_force(wind, 0, 0, 0, polar), rel=1e-12)


def test_den_hartog_sign():
    round_wire = WindParameters()
    assert den_hartog_parameter(round_wire) == pytest.approx(1.2)
    assert aerodynamic_damping_per_length(round_wire) > 0
    # textbook form for a horizontal wind: c = rho U d (C_L' + C_D) / 2
    assert aerodynamic_damping_per_length(round_wire) == pytest.approx(0.5 * 1.225 * 20.0 * 0.01236 * 1.2, rel=1e-12)
    # worn wire with dC_L/dalpha = -2: H = -0.8 < 0, negative damping, galloping-prone
    worn = WindParameters(lift_slope=-2.0)
    assert den_hartog_parameter(worn) == pytest.approx(-0.8)
    assert aerodynamic_damping_per_length(worn) < 0
    mode = ContactWireMode()
    c_modal = modal_aerodynamic_damping(worn, mode)
    assert c_modal == pytest.approx(aerodynamic_damping_per_length(worn) * 30.0, rel=1e-12)  # int phi^2 = L/2
    load = wind_load(worn, mode, duration=20.0)
    assert load.galloping_prone and not load.stable and math.isnan(load.wire_response_sd)
    assert not wind_load(round_wire, mode, duration=20.0).galloping_prone
    with pytest.raises(ParameterError, match="galloping"):
        generalised_wind_force(np.arange(64) * 0.01, worn, mode, net_damping_filter=True)


def test_admittance_ratio_is_the_damping_ratio_at_resonance():
    m, k, c_s, c_n = 1.5, 1200.0, 0.42, 5.0
    fn = math.sqrt(k / m) / (2 * math.pi)
    assert abs(admittance_ratio(fn, m, k, c_s, c_n)) == pytest.approx(c_s / c_n, rel=1e-12)
    assert abs(admittance_ratio(1e-3, m, k, c_s, c_n)) == pytest.approx(1.0, abs=1e-6)
    # a sinusoid at f_n on a periodic grid (integer number of cycles) is scaled exactly
    n, dt = 4000, 1.0 / (fn * 40)  # 100 cycles, 40 samples per cycle
    t = np.arange(n) * dt
    y = apply_admittance_ratio(np.sin(2 * np.pi * fn * t), dt, m, k, c_s, c_n)
    assert np.max(np.abs(y)) == pytest.approx(c_s / c_n, rel=1e-9)
    # negative aerodynamic damping amplifies: c_n < c_s
    assert abs(admittance_ratio(fn, m, k, c_s, 0.2)) == pytest.approx(2.1, rel=1e-12)


def test_vortex_shedding_frequency():
    assert vortex_shedding_frequency(10.0, 0.01, 0.2) == pytest.approx(200.0)
    load = wind_load(duration=20.0)
    assert load.lock_in_wind_speed == pytest.approx(load.mode.natural_frequency * 0.01236 / 0.2)


def test_zero_wind_gives_zero_load():
    load = wind_load(WindParameters(mean_wind_speed=0.0), duration=20.0)
    d = load.to_dict()
    assert d["mean_vertical_load_N_m"] == 0 and d["generalised_force_sd_N"] == 0
    assert np.all(load.turbulent_generalised_force == 0) and d["aerodynamic_damping_N_s_m2"] == 0


def test_wind_force_callable_interpolates_the_series():
    load = wind_load(WindParameters(lift_coefficient=0.2), duration=10.0, time_step=0.01)
    fun = load.wind_force()
    np.testing.assert_allclose(fun(load.time), load.generalised_force, rtol=0, atol=1e-12)
    mid = 0.5 * (load.generalised_force[3] + load.generalised_force[4])
    assert fun(0.035) == pytest.approx(mid, rel=1e-9)
    assert fun(10.0) == pytest.approx(load.generalised_force[0], rel=1e-12)  # periodic
    steady = load.wind_force(include_turbulence=False)
    assert steady(3.3) == pytest.approx(load.mean_generalised_force, rel=1e-12)


@pytest.mark.parametrize(
    "kwargs,needles",
    [
        ({"mean_wind_speed": -1.0}, ["mean_wind_speed = -1.0", "[0, inf)", "[m/s]"]),
        ({"turbulence_intensity": 0.0}, ["turbulence_intensity = 0.0", "(0, 1)"]),
        ({"turbulence_intensity": 1.0}, ["turbulence_intensity = 1.0", "(0, 1)"]),
        ({"turbulence_intensity": 1.7}, ["turbulence_intensity = 1.7", "(0, 1)"]),
        ({"spectrum": "kaimel"}, ["spectrum = 'kaimel'", "did you mean 'kaimal'", "kaimal, von_karman, davenport"]),
        ({"vertical_spectrum": "davenport"}, ["vertical_spectrum = 'davenport'", "kaimal, von_karman, panofsky"]),
        ({"component": "verticle"}, ["component", "did you mean 'vertical'"]),
        ({"height": 0.01}, ["height = 0.01", "above the roughness length"]),
        ({"wind_speed": 3.0}, ["unknown WindParameters parameter 'wind_speed'", "did you mean 'mean_wind_speed'"]),
    ],
)
def test_bad_input_names_parameter_and_range(kwargs, needles):
    with pytest.raises(ParameterError) as err:
        WindParameters(**kwargs)
    message = str(err.value)
    assert "\n" not in message
    for needle in needles:
        assert needle in message
