"""Paper Table 2 study (pantodyn.studies.table2): closed-form columns against the paper,
the one calibration, and the physics of the computed SD and P columns."""

import math

import numpy as np
import pytest
from scipy import stats

from pantodyn.errors import ParameterError
from pantodyn.rom import simulate
from pantodyn.studies.table2 import (
    PAPER_TABLE2,
    RELIABILITY_HORIZON_S,
    analysed_force,
    calibrate_excitation,
    table2_study,
    validate_losses,
)


@pytest.fixture(scope="module")
def study():
    return table2_study()


def rows_by_loss(study):
    return {r["stiffness_loss_percent"]: r for r in study.rows}


def test_closed_form_columns_match_the_paper(study):
    for row in study.rows:
        paper = PAPER_TABLE2[row["stiffness_loss_percent"]]
        assert row["k_c_N_per_m"] == pytest.approx(paper["k_c_N_per_m"], rel=1e-12)
        # the paper prints omega_n with 2 decimals (rounding +-0.005): 0.01 is twice that
        assert abs(row["natural_frequency_rad_s"] - paper["natural_frequency_rad_s"]) <= 0.01
        # R(100) printed with 3 decimals (+-0.0005); the paper's 10 % and 30 % entries sit 0.0008
        # and 0.0009 below exp(-lambda0 T k0/k), so 0.002 holds them and rejects any other beta
        assert abs(row["reliability_100s"] - paper["reliability_100s"]) <= 0.002


def test_reliability_is_the_closed_form_of_eq12(study):
    # constant stiffness: R = exp(-lambda0 T k0 / k); Gauss-Legendre is exact for a constant rate
    k0 = study.parameters.k_c
    for row in study.rows:
        expected = math.exp(-1e-3 * RELIABILITY_HORIZON_S * k0 / row["k_c_N_per_m"])
        assert row["reliability_100s"] == pytest.approx(expected, rel=1e-12)


def test_mean_contact_force_is_the_uplift(study):
    # k_p = 0: the stationary mean of F_int is F_up = 70 N exactly (Eq. 5 averaged); the 95 s
    # sample mean scatters by ~0.02 N (low-frequency wind), far inside the 0.5 N the issue allows
    for row in study.rows:
        assert abs(row["mean_contact_force_N"] - row["paper_mean_contact_force_N"]) <= 0.5


def test_calibration_gives_the_paper_baseline_sd(study):
    cal = study.calibration
    assert cal.target_sd_N == PAPER_TABLE2[0.0]["contact_force_sd_N"]
    # closed-form s from the exact superposition F(s) = F_0 + s F_1 (bilateral contact is
    # linear in Q_w): the only error is round-off of the propagation, ~1e-9 N
    assert cal.achieved_sd_N == pytest.approx(12.0, abs=1e-6)
    assert rows_by_loss(study)[0.0]["contact_force_sd_N"] == pytest.approx(12.0, abs=1e-6)
    # one factor for every loss
    assert {r["excitation_scale_factor"] for r in study.rows} == {cal.scale_factor}


def test_superposition_behind_the_closed_form(baseline):
    # F is linear in the wind force for the bilateral law: F(s) - F(0) = s (F(1) - F(0))
    from pantodyn.studies.wind_coupling import rom_wind_coupling

    params, scenario = baseline
    scenario = scenario.replace(duration=10.0)
    coupling = rom_wind_coupling(params, scenario.span_length)
    p = coupling.with_damping(params)
    runs = [simulate(p, scenario, wind_force=coupling.wind_force(seed=0, include_mean=False, turbulence_scale=s))
            for s in (0.0, 1.0, 50.0)]
    f0, f1, f50 = (r.contact_force for r in runs)
    # 1e-6 N: round-off of 1e4 steps of a linear recursion on forces of order 100 N
    assert np.max(np.abs(f50 - f0 - 50.0 * (f1 - f0))) < 1e-6


def test_unilateral_root_find_agrees_with_the_closed_form(baseline):
    # the force never reaches zero at SD 12 N (mean 70 N), so the contact law cannot matter:
    # the brentq branch (unilateral) must land on the closed-form factor (bilateral)
    params, scenario = baseline
    short = scenario.replace(duration=20.0)
    bil = calibrate_excitation(params=params, scenario=short)
    uni = calibrate_excitation(params=params, scenario=short.replace(contact_law="unilateral"))
    assert "brentq" in uni.method and "closed form" in bil.method
    # brentq xtol is 1e-8 of the factor; unilateral and bilateral solvers agree to ~1e-9 N
    assert uni.scale_factor == pytest.approx(bil.scale_factor, rel=1e-6)
    assert uni.achieved_sd_N == pytest.approx(12.0, rel=1e-6)


def test_stiffness_variation_part_grows_as_the_mode_nears_span_passing(study):
    # derived: the first coupled mode sqrt(k_c/(m_c+m_p)) stays above the span-passing
    # frequency and falls towards it, so the periodic response grows monotonically
    rows = sorted(study.rows, key=lambda r: r["stiffness_loss_percent"])
    w_span = 2 * math.pi * study.scenario.speed / study.scenario.span_length
    w1 = [r["coupled_frequency_rad_s"] for r in rows]
    assert all(w > w_span for w in w1) and np.all(np.diff(w1) < 0)
    assert np.all(np.diff([r["contact_force_sd_stiffness_variation_N"] for r in rows]) > 0)


def test_wind_part_follows_the_resonant_estimate(study):
    # derived (rigid contact, light damping): sigma_F^2 = S_Q(f_1) m_p^2 k_c / (4 M^2 c), so between
    # two losses sigma ratio = sqrt(k ratio * S_Q(f_1) ratio). The neglected off-resonance background
    # is ~3 % of sigma^2 at 0 % and changes little with k_c: 2 % on the ratio
    rows = sorted(study.rows, key=lambda r: r["stiffness_loss_percent"])
    a, b = rows[0], rows[-1]
    estimate = math.sqrt(b["k_c_N_per_m"] / a["k_c_N_per_m"]
                         * b["wind_psd_at_coupled_mode_N2_per_Hz"] / a["wind_psd_at_coupled_mode_N2_per_Hz"])
    spectral = b["contact_force_sd_frequency_domain_N"] / a["contact_force_sd_frequency_domain_N"]
    assert spectral == pytest.approx(estimate, rel=0.02)
    # the wind spectrum falls slower than f^-3 at the mode, so the wind part grows by < 10 %
    assert all(r["wind_psd_slope_at_coupled_mode"] < 3 for r in rows)
    assert 1.0 < spectral < 1.1


def test_time_domain_wind_part_matches_the_spectral_sd(study):
    # one 95 s record of a resonant response (decay time 1/(zeta w_1) ~ 1.5 s, ~60 independent
    # stretches): the SD scatters by ~9 %; 25 % is about 3 standard errors
    for row in study.rows:
        assert row["contact_force_sd_wind_N"] == pytest.approx(row["contact_force_sd_frequency_domain_N"], rel=0.25)


def test_total_sd_is_the_quadrature_sum_and_grows_less_than_the_paper(study):
    rows = sorted(study.rows, key=lambda r: r["stiffness_loss_percent"])
    for r in rows:
        # periodic and random parts are uncorrelated: the cross term of a 95 s record is < 5 %
        parts = r["contact_force_sd_stiffness_variation_N"] ** 2 + r["contact_force_sd_wind_N"] ** 2
        assert r["contact_force_sd_N"] ** 2 == pytest.approx(parts, rel=0.05)
    sd = [r["contact_force_sd_N"] for r in rows]
    assert np.all(np.diff(sd) > 0)
    assert sd[-1] / sd[0] < rows[-1]["paper_contact_force_sd_N"] / rows[0]["paper_contact_force_sd_N"]


def test_gaussian_p_is_phi_of_minus_mean_over_sd(study):
    for r in study.rows:
        assert r["p_contact_loss_gaussian"] == pytest.approx(
            stats.norm.cdf(-r["mean_contact_force_N"] / r["contact_force_sd_N"]), rel=1e-9)
        assert r["paper_p_contact_loss_gaussian"] == pytest.approx(
            stats.norm.cdf(-r["paper_mean_contact_force_N"] / r["paper_contact_force_sd_N"]), rel=1e-12)
        # the SD a Gaussian force would need for the paper's P, checked by inversion
        assert stats.norm.cdf(-70.0 / r["gaussian_sd_for_paper_p_N"]) == pytest.approx(r["paper_p_contact_loss"], rel=1e-9)
    # the paper's own 0 % row: Phi(-70/12) = 2.7e-9, not 0.010
    assert rows_by_loss(study)[0.0]["paper_p_contact_loss_gaussian"] == pytest.approx(2.7e-9, rel=0.02)


def test_time_fraction_p_is_consistent_with_a_near_gaussian_force(study):
    # fewer than one sample below zero is expected, N Phi(-F_m/sigma) < 1 (0.22 at 30 % loss), so a
    # record with none is what a near-Gaussian force gives; the paper's P would mean ~1000-5000
    for r in study.rows:
        n = round(1 / r["p_contact_loss_resolution"])
        assert n * r["p_contact_loss_gaussian"] < 1
        assert r["p_contact_loss"] == 0.0


def test_analysed_force_is_what_the_indicators_use(baseline):
    params, scenario = baseline
    run = simulate(params, scenario.replace(duration=10.0, lowpass_hz=20.0))
    f = analysed_force(run)
    assert f.std() == pytest.approx(run.indicators.contact_force_sd_N, rel=1e-12)
    assert f.mean() == pytest.approx(run.indicators.mean_contact_force_N, rel=1e-12)


@pytest.mark.parametrize("bad", [[100.0], [-1.0], [float("nan")], [], [10.0, 10.0]])
def test_bad_losses_are_rejected(bad):
    with pytest.raises(ParameterError):
        validate_losses(bad)


def test_loss_outside_the_paper_has_null_paper_values(baseline):
    params, scenario = baseline
    res = table2_study([15.0], params=params, scenario=scenario.replace(duration=10.0))
    row = res.rows[0]
    assert row["paper_contact_force_sd_N"] is None and row["paper_k_c_N_per_m"] is None
    assert row["k_c_N_per_m"] == pytest.approx(1020.0)
    # calibrated without a 0 % row in the list: still 12 N at the baseline
    assert res.calibration.achieved_sd_N == pytest.approx(12.0, abs=1e-6)
