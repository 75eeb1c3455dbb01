"""Wind study and the wind-to-ROM mapping (pantodyn.studies.wind_study, .wind_coupling)."""

import math

import numpy as np
import pytest

from pantodyn.errors import ParameterError
from pantodyn.rom import contact_force_sd_from_psd
from pantodyn.studies.table2 import frequency_grid
from pantodyn.studies.wind_coupling import default_mass_per_length, rom_wind_coupling
from pantodyn.studies.wind_study import CASES, study_wind, wind_study


@pytest.fixture(scope="module")
def short(baseline):
    params, scenario = baseline
    return params, scenario.replace(duration=30.0)


def test_mapping_keeps_the_modal_acceleration(baseline):
    params, scenario = baseline
    c = rom_wind_coupling(params, scenario.span_length, study_wind())
    # half-sine span mode measured at mid-span: M = mu L / 2 (closed form)
    assert c.physical_modal_mass == pytest.approx(default_mass_per_length() * scenario.span_length / 2, rel=1e-12)
    assert c.mean_force / params.m_c == pytest.approx(c.physical_mean_force / c.physical_modal_mass, rel=1e-12)
    # hence the static deflection of the ROM equals that of the physical mode, Q/K with K = M omega^2
    omega2 = params.k_c / params.m_c
    assert c.mean_force / params.k_c == pytest.approx(c.physical_mean_force / (c.physical_modal_mass * omega2), rel=1e-12)
    # and the aerodynamic damping ratio c / (2 m omega) is the physical one
    assert c.aerodynamic_damping / params.m_c == pytest.approx(c.physical_aerodynamic_damping / c.physical_modal_mass, rel=1e-12)
    f = np.array([0.5, 1.8, 5.0])
    from pantodyn.wind import generalised_buffeting_psd

    assert np.allclose(c.psd(f), c.modal_mass_ratio**2 * generalised_buffeting_psd(c.wind, c.mode)(f), rtol=1e-12)


def test_galloping_damping_is_rejected(baseline):
    params, scenario = baseline
    # Den Hartog: dC_L/dalpha + C_D < 0 makes c_aero negative; strong enough, c_c + c_aero <= 0
    wind = study_wind(lift_slope=-60.0, mean_wind_speed=40.0)
    c = rom_wind_coupling(params, scenario.span_length, wind)
    with pytest.raises(ParameterError, match="galloping"):
        c.with_damping(params)


def test_same_seed_is_bit_identical_and_seeds_differ(short):
    params, scenario = short
    a = wind_study(params, scenario, seed=3)
    b = wind_study(params, scenario, seed=3)
    c = wind_study(params, scenario, seed=4)
    for name, *_ in CASES:
        assert np.array_equal(a.runs[name].contact_force, b.runs[name].contact_force)
    assert not np.array_equal(a.runs["turbulence only"].contact_force, c.runs["turbulence only"].contact_force)
    # the cases share one turbulent series: both - steady = turbulence - none, to round-off
    q = {n: a.runs[n].dataset["wind_force"].values for n, *_ in CASES}
    assert np.allclose(q["steady + turbulence"] - q["steady only"], q["turbulence only"], rtol=0, atol=1e-12)


def test_uniform_stiffness_closed_forms(short):
    params, scenario = short
    res = wind_study(params, scenario.replace(stiffness_variation=0.0))
    none, steady = res.case("no wind"), res.case("steady only")
    # constant k_c and a constant load: no fluctuation at all, x_c shifts by Q_mean / k_c, and
    # with k_p = 0 the mean contact force stays F_up (Eq. 5 in statics)
    assert steady.indicators.contact_force_sd_N < 1e-9
    assert steady.mean_wire_displacement_m - none.mean_wire_displacement_m == pytest.approx(
        res.coupling.mean_force / params.k_c, rel=1e-6)
    assert steady.indicators.mean_contact_force_N == pytest.approx(params.F_up, abs=1e-9)
    f = {x["claim"]: x for x in res.findings()}
    assert f["the SD (and P) are governed by the turbulent part, the steady part contributes only weakly"]["supported"]
    assert f["a turbulence-only wind misplaces the static deflection"]["supported"]
    assert not f["a turbulence-only wind misplaces the mean contact force"]["supported"]


def test_steady_wind_scales_the_periodic_response(short):
    # with k_p = 0 and c_int = 0 the (x_c, x_p - x_c) fluctuations are driven by the total static
    # load F_up + Q_mean alone, so SD(steady) / SD(no wind) = (F_up + Q_mean) / F_up; the
    # aerodynamic damping (+0.2 N s/m on ~12 N s/m of the mode) moves it by < 0.5 %
    params, scenario = short
    res = wind_study(params, scenario)
    none, steady = res.case("no wind"), res.case("steady only")
    ratio = steady.indicators.contact_force_sd_N / none.indicators.contact_force_sd_N
    assert ratio == pytest.approx((params.F_up + res.coupling.mean_force) / params.F_up, rel=5e-3)
    f = {x["claim"]: x for x in res.findings()}
    claim = f["the SD (and P) are governed by the turbulent part, the steady part contributes only weakly"]
    d_steady = steady.indicators.contact_force_sd_N**2 - none.indicators.contact_force_sd_N**2
    d_turb = res.case("turbulence only").indicators.contact_force_sd_N**2 - none.indicators.contact_force_sd_N**2
    assert claim["supported"] == (d_turb > d_steady)


def test_turbulent_part_matches_the_spectral_sd(short):
    # alpha = 0: F is the LTI response, SD from int |H|^2 S_Q df; one 25 s window of a resonant
    # response (decay ~1.5 s, ~17 independent stretches) scatters by ~17 %: 50 % is ~3 standard errors
    params, scenario = short
    s = scenario.replace(stiffness_variation=0.0)
    res = wind_study(params, s, turbulence_scale=10.0)
    p = res.coupling.with_damping(params)
    grid = frequency_grid(p, s)
    spectral = 10.0 * contact_force_sd_from_psd(p, grid, res.coupling.psd(grid))
    assert res.case("turbulence only").indicators.contact_force_sd_N == pytest.approx(spectral, rel=0.5)


def test_bad_turbulence_scale(short):
    params, scenario = short
    with pytest.raises(ParameterError):
        wind_study(params, scenario, turbulence_scale=-1.0)
    with pytest.raises(ParameterError):
        wind_study(params, scenario, turbulence_scale=math.nan)
