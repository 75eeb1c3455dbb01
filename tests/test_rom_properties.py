"""Property tests (hypothesis): invariants that hold for any valid parameter set."""

import numpy as np
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from pantodyn.rom import ROMParameters, Scenario, coupled_modes, simulate, transfer_wind_to_force

positive = lambda lo, hi: st.floats(lo, hi, allow_nan=False, allow_infinity=False)

params_strategy = st.builds(
    ROMParameters,
    m_c=positive(0.5, 50.0),
    c_c=positive(0.0, 20.0),
    k_c=positive(200.0, 5000.0),
    m_p=positive(1.0, 20.0),
    c_p=positive(0.0, 50.0),
    k_p=st.just(0.0),
    k_int=positive(1e4, 1e5),
    c_int=positive(0.0, 10.0),
    F_up=positive(20.0, 150.0),
)


@settings(max_examples=25, deadline=None)
@given(params=params_strategy)
def test_static_contact_force_equals_uplift(params):
    # k_p = 0: the pantograph equation in equilibrium leaves F_int = F_up for any wire (Eq. 5)
    result = simulate(params, Scenario(stiffness_variation=0.0, duration=1.0))
    assert np.allclose(result.contact_force, params.F_up, rtol=1e-8)


@settings(max_examples=25, deadline=None)
@given(params=params_strategy)
def test_coupled_modes_are_stable_and_bracket_the_uncoupled_ones(params):
    modes = coupled_modes(params)
    assert np.all(modes.damping_ratios >= -1e-12)  # an undamped system gives +-1e-16 round-off
    # the coupled fundamental lies below the wire's own frequency (the head mass rides on it)
    assert modes.undamped_frequencies_rad_s[0] <= np.sqrt(params.k_c / params.m_c) * (1 + 1e-12)


@settings(max_examples=25, deadline=None)
@given(params=params_strategy)
def test_static_gain_of_wind_transfer_function(params):
    # at zero frequency with k_p = 0 the pantograph keeps F_int = F_up: a static wind force
    # moves both bodies but does not change the contact force
    assert abs(transfer_wind_to_force(params, np.array([0.0]))[0]) < 1e-9


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), rms=positive(1e-4, 5e-3))
def test_netcdf_round_trip(tmp_path_factory, seed, rms):
    from pantodyn.presets import load_preset

    preset = load_preset("paper-baseline")
    params = ROMParameters(**preset.section("rom"))
    scenario = Scenario(**preset.section("scenario")).replace(duration=2.0, analysis_start=0.0, irregularity_rms=rms, seed=seed)
    result = simulate(params, scenario)
    path = tmp_path_factory.mktemp("nc") / "r.nc"
    result.to_netcdf(path)
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert np.array_equal(ds["contact_force"].values, result.contact_force)
        assert ds.attrs["parameter_seed"] == seed
        assert ds.attrs["contact_force_sd_N"] == result.indicators.contact_force_sd_N
