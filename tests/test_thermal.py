"""Electrical-thermal module (paper Section 3.3, Eq. 14): contact law, heat balance, Arrhenius."""

import math

import numpy as np
import pytest
from scipy import optimize

from pantodyn.errors import ParameterError
from pantodyn.thermal import (
    BOLTZMANN_EV_PER_K,
    ArrheniusAcceleration,
    ContactResistanceLaw,
    ContactWire,
    ThermalEnvironment,
    arrhenius_acceleration_factor,
    assess_thermal_acceleration,
    conductor_temperature,
    contact_power,
    contact_resistance,
    heat_balance_terms,
    joule_heating,
    mean_contact_power,
)

# ------------------------------------------------------------------------------------------
# Eq. (14) and the contact
# ------------------------------------------------------------------------------------------


def test_joule_heating_is_i_squared_r():
    # exact arithmetic: round-off only
    assert joule_heating(300.0, 0.01) == pytest.approx(900.0, rel=1e-15)
    np.testing.assert_allclose(joule_heating([0.0, 2.0], [5.0, 3.0]), [0.0, 12.0], rtol=1e-15)
    assert joule_heating(1.0, np.inf) == np.inf
    assert joule_heating(0.0, np.inf) == 0.0  # no current, no heat even through an open contact


@pytest.mark.parametrize("exponent", [0.5, 1.0 / 3.0])
def test_contact_resistance_is_monotone_decreasing_in_force(exponent):
    f = np.geomspace(0.1, 1000.0, 400)
    r = contact_resistance(f, exponent=exponent)
    assert np.all(np.diff(r) < 0)
    assert np.all(np.isfinite(r))
    # reference point and the power law: R(F0) = R0, R(8 F0) = R0 / 8^n (round-off only)
    assert contact_resistance(70.0, reference_resistance=0.02, exponent=exponent) == pytest.approx(0.02, rel=1e-15)
    assert contact_resistance(560.0, exponent=exponent) == pytest.approx(0.01 / 8**exponent, rel=1e-14)


def test_contact_loss_is_explicit():
    assert np.all(np.isinf(contact_resistance([0.0, -5.0])))
    law = ContactResistanceLaw(arc_voltage=25.0)
    # arc model: P = U_arc |I| during loss; open model: the current is interrupted
    np.testing.assert_allclose(contact_power([-1.0, 0.0], 300.0, law=law), [7500.0, 7500.0], rtol=1e-15)
    np.testing.assert_allclose(contact_power([-1.0, 0.0], 300.0, law=law, contact_loss="open"), [0.0, 0.0])
    assert contact_power(70.0, 300.0, law=law) == pytest.approx(300.0**2 * law.reference_resistance, rel=1e-15)


def test_force_fluctuation_raises_mean_contact_heating_by_jensen():
    law = ContactResistanceLaw(exponent=0.5)
    f0 = law.reference_force
    # Two-point record F in {F0/4, 4 F0}: R in {2 R0, R0/2}, mean 1.25 R0; mean force 2.125 F0
    # gives R0 / sqrt(2.125). Exact closed form; round-off only.
    force = np.array([f0 / 4, 4 * f0] * 50)
    heat = mean_contact_power(force, 100.0, law=law)
    assert heat.mean_power_W == pytest.approx(100.0**2 * 1.25 * law.reference_resistance, rel=1e-14)
    assert heat.jensen_ratio == pytest.approx(1.25 * math.sqrt(2.125), rel=1e-14)
    assert heat.jensen_ratio > 1
    # a Gaussian fluctuation (no loss) also raises it, a steady force does not
    rng = np.random.default_rng(1)
    noisy = mean_contact_power(70.0 + 12.0 * rng.standard_normal(20_000), 300.0, law=law)
    steady = mean_contact_power(np.full(100, 70.0), 300.0, law=law)
    assert noisy.jensen_ratio > 1.0
    assert steady.jensen_ratio == pytest.approx(1.0, rel=1e-14)


def test_contact_loss_adds_arc_power():
    law = ContactResistanceLaw()
    force = np.r_[np.full(90, 70.0), np.zeros(10)]
    heat = mean_contact_power(force, 200.0, law=law)
    assert heat.contact_loss_fraction == pytest.approx(0.1, rel=1e-15)
    # 10 % of samples arcing at U_arc I, 90 % at I^2 R0: exact
    assert heat.mean_arc_power_W == pytest.approx(0.1 * law.arc_voltage * 200.0, rel=1e-14)
    assert heat.mean_joule_power_W == pytest.approx(0.9 * 200.0**2 * law.reference_resistance, rel=1e-14)
    assert heat.mean_power_W > mean_contact_power(np.full(100, 70.0), 200.0, law=law).mean_power_W


# ------------------------------------------------------------------------------------------
# Heat balance: linerate's solver against two independent solutions
# ------------------------------------------------------------------------------------------


def _ieee738_net_heat(t_c_k, current, wire, env):
    """IEEE Std 738-2012 steady heat balance coded from the standard, independently of linerate.

    Clause 4.4.3 (forced convection, Eqs. 3a/3b with K_angle Eq. 4a), 4.4.3.2 (natural,
    Eq. 5c), 4.4.4 (radiation, Eq. 7b), 4.4.5 solar gain q_s = alpha Q D with the given
    global radiation, air properties Eqs. 13a, 14a, 15a. Temperatures in degC inside.
    """
    ts = t_c_k - 273.15
    ta = env.air_temperature - 273.15
    d = wire.diameter
    tf = 0.5 * (ts + ta)
    mu = 1.458e-6 * (tf + 273.0) ** 1.5 / (tf + 383.4)
    he = env.altitude
    rho = (1.293 - 1.525e-4 * he + 6.379e-9 * he**2) / (1.0 + 0.00367 * tf)
    kf = 2.424e-2 + 7.477e-5 * tf - 4.407e-9 * tf**2
    re = d * rho * env.wind_speed / mu
    phi = env.wind_angle
    k_angle = 1.194 - math.cos(phi) + 0.194 * math.cos(2 * phi) + 0.368 * math.sin(2 * phi)
    qc1 = k_angle * (1.01 + 1.35 * re**0.52) * kf * (ts - ta)
    qc2 = k_angle * 0.754 * re**0.6 * kf * (ts - ta)
    qn = 3.645 * rho**0.5 * d**0.75 * (ts - ta) ** 1.25 if ts > ta else 0.0
    qc = max(qc1, qc2, qn)
    qr = 17.8 * d * wire.emissivity * (((ts + 273.0) / 100.0) ** 4 - ((ta + 273.0) / 100.0) ** 4)
    qs = wire.solar_absorptivity * env.solar_radiation * d
    r = wire.resistance_20c * (1.0 + wire.temperature_coefficient * (ts - 20.0))
    return current**2 * r + qs - qc - qr


CASES = [
    (300.0, ThermalEnvironment()),
    (560.0, ThermalEnvironment()),
    (400.0, ThermalEnvironment(wind_speed=3.0, wind_angle=math.pi / 4, air_temperature=283.15, solar_radiation=0.0)),
    (200.0, ThermalEnvironment(wind_speed=0.0, solar_radiation=500.0, altitude=1500.0)),
]


@pytest.mark.parametrize("current, env", CASES)
def test_steady_temperature_matches_root_of_linerate_heat_balance(current, env):
    wire = ContactWire()
    t_solver = conductor_temperature(current, wire, env, tolerance=1e-6)
    # independent root-find (Brent) of linerate's own heat-balance terms
    t_brent = optimize.brentq(
        lambda t: heat_balance_terms(t, current, wire, env)["net"], env.air_temperature, 700.0, xtol=1e-9
    )
    # bisection bracket 1e-6 K -> error <= 5e-7 K; Brent to 1e-9 K: agree within 1e-6 K
    assert t_solver == pytest.approx(t_brent, abs=1e-6)


@pytest.mark.parametrize("current, env", CASES)
def test_steady_temperature_matches_independent_ieee738_implementation(current, env):
    wire = ContactWire()
    t_pantodyn = conductor_temperature(current, wire, env, tolerance=1e-6)
    t_ieee = optimize.brentq(lambda t: _ieee738_net_heat(t, current, wire, env), env.air_temperature + 1e-9, 700.0, xtol=1e-9)
    # The two codings differ only in constants the standard rounds: 273 vs 273.15 in the
    # radiation term and 17.8 vs pi sigma_B 1e8 = 17.81 (0.07 % of q_r, q_r < 25 % of the
    # cooling here): below 0.05 K on a 10-60 K temperature rise.
    assert t_pantodyn == pytest.approx(t_ieee, abs=0.05)


def test_heat_balance_vanishes_at_the_steady_temperature_and_is_vectorised():
    currents = np.array([0.0, 250.0, 500.0])
    temps = conductor_temperature(currents, tolerance=1e-6)
    assert temps.shape == (3,)
    assert np.all(np.diff(temps) > 0)  # more current, hotter wire
    net = heat_balance_terms(temps, currents)["net"]
    # |d(net)/dT| ~ 1-2 W/m/K, bracket 1e-6 K -> |net| < 1e-5 W/m
    np.testing.assert_allclose(net, 0.0, atol=1e-5)
    # solar gain alone warms the wire above the air (I = 0)
    assert temps[0] > ThermalEnvironment().air_temperature


def test_more_wind_cools_the_wire():
    t = [conductor_temperature(400.0, environment=ThermalEnvironment(wind_speed=v)) for v in (0.0, 1.0, 5.0)]
    assert t[0] > t[1] > t[2]


def test_wire_resistance_law():
    wire = ContactWire()
    assert wire.resistance(293.15) == pytest.approx(0.2113e-3, rel=1e-15)  # standards.md R20
    # Matthiessen-derived alpha: rho_Cu alpha_Cu / rho_CuMg (assumption documented in the module)
    assert wire.temperature_coefficient == pytest.approx(0.00393 / 58e6 / (0.2113e-3 * 120e-6), rel=1e-12)


# ------------------------------------------------------------------------------------------
# Arrhenius
# ------------------------------------------------------------------------------------------


def test_arrhenius_is_one_at_reference_and_increasing():
    assert arrhenius_acceleration_factor(293.15) == 1.0
    assert ArrheniusAcceleration(reference_temperature=330.0)(330.0) == 1.0
    t = np.linspace(250.0, 450.0, 201)
    af = arrhenius_acceleration_factor(t)
    assert np.all(np.diff(af) > 0)
    assert np.all(af[t < 293.15] < 1) and np.all(af[t > 293.15] > 1)
    # closed form and the chain property AF(T; Tref) = AF(T; Tm) AF(Tm; Tref) (round-off only)
    ea = 0.7
    expected = math.exp(ea / BOLTZMANN_EV_PER_K * (1 / 293.15 - 1 / 353.15))
    assert arrhenius_acceleration_factor(353.15, activation_energy=ea) == pytest.approx(expected, rel=1e-14)
    chain = arrhenius_acceleration_factor(353.15, reference_temperature=323.15) * arrhenius_acceleration_factor(323.15)
    assert chain == pytest.approx(expected, rel=1e-13)


def test_assessment_links_temperature_and_acceleration():
    a = assess_thermal_acceleration(400.0)
    assert a.acceleration_factor == pytest.approx(arrhenius_acceleration_factor(a.conductor_temperature_K), rel=1e-15)
    # heat-balance residual at the returned temperature (bisection bracket 1e-4 K, slope ~2 W/m/K)
    residual = a.joule_W_per_m + a.solar_W_per_m - a.convective_W_per_m - a.radiative_W_per_m
    assert abs(residual) < 1e-3
    assert a.to_dict()["model"] == "ieee738"
    assert "AF" in a.summary()


@pytest.mark.parametrize(
    "call",
    [
        lambda: conductor_temperature(-1.0),
        lambda: conductor_temperature(5000.0),  # beyond the 773 K search range
        lambda: conductor_temperature(100.0, model="ieee783"),
        lambda: ContactWire(emissivity=1.5),
        lambda: ThermalEnvironment(wind_speed=-1.0),
        lambda: arrhenius_acceleration_factor(0.0),
        lambda: arrhenius_acceleration_factor(300.0, activation_energy=-0.1),
        lambda: contact_resistance(10.0, exponent=0.0),
        lambda: contact_power(10.0, 1.0, contact_loss="spark"),
        lambda: mean_contact_power([[1.0]], 1.0),
    ],
)
def test_bad_input_raises_parameter_error(call):
    with pytest.raises(ParameterError):
        call()
