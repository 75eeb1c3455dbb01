"""Parameter objects of the reduced-order model: validation, immutability, Table 2 column."""

import math

import pytest

from pantodyn.errors import ParameterError
from pantodyn.rom import ROMParameters, Scenario, uncoupled_natural_frequency


def test_paper_table2_natural_frequency_column(baseline):
    # Paper Table 2 prints omega_n to 0.01 rad/s; sqrt(k_c/m_c) with m_c = 1.5 kg must round to
    # the printed value, so the tolerance is half a unit of the last printed digit.
    params, _ = baseline
    for loss, paper in [(0, 28.28), (10, 26.83), (20, 25.30), (30, 23.66)]:
        assert abs(uncoupled_natural_frequency(params.with_stiffness_loss(loss)) - paper) <= 0.005


def test_stiffness_loss_is_applied_to_k_c_only(baseline):
    params, _ = baseline
    degraded = params.with_stiffness_loss(25)
    assert degraded.k_c == pytest.approx(0.75 * params.k_c, rel=1e-15)
    assert degraded.model_dump() | {"k_c": params.k_c} == params.model_dump()


@pytest.mark.parametrize(
    "change, words",
    [
        ({"m_c": -1.0}, ["m_c", "(0, inf)", "kg"]),
        ({"m_p": 0.0}, ["m_p", "(0, inf)"]),
        ({"k_c": math.nan}, ["k_c", "finite"]),
        ({"F_up": math.inf}, ["F_up", "finite"]),
        ({"c_c": -0.1}, ["c_c", "[0, inf)", "N s/m"]),
    ],
)
def test_out_of_range_values_name_the_parameter_and_range(baseline, change, words):
    params, _ = baseline
    with pytest.raises(ParameterError) as err:
        params.replace(**change)
    message = str(err.value)
    assert "\n" not in message
    for word in words:
        assert word in message


def test_unknown_key_gets_did_you_mean(baseline):
    params, _ = baseline
    with pytest.raises(ParameterError, match="did you mean 'k_int'"):
        ROMParameters(**params.model_dump(), k_imt=1.0)


def test_parameters_are_immutable(baseline):
    params, _ = baseline
    with pytest.raises(Exception):
        params.k_c = 1.0


@pytest.mark.parametrize("loss", [-1.0, 100.0, math.nan])
def test_stiffness_loss_range(baseline, loss):
    params, _ = baseline
    with pytest.raises(ParameterError, match=r"\[0, 100\)"):
        params.with_stiffness_loss(loss)


def test_scenario_consistency_checks():
    with pytest.raises(ParameterError, match="k_c\\(x\\) > 0"):
        Scenario(stiffness_variation=0.7, dropper_harmonic=0.4)
    with pytest.raises(ParameterError, match="contact_law"):
        Scenario(contact_law="sticky")
    with pytest.raises(ParameterError, match="analysis_start"):
        Scenario(duration=1.0, analysis_start=2.0)


def test_static_load_test_gives_k_eq_of_eq_10(baseline):
    from pantodyn.rom.modal import static_load_test

    params, _ = baseline
    for loss in (0, 10, 20, 30):
        for p in (params.with_stiffness_loss(loss), params.with_stiffness_loss(loss).replace(k_p=500.0)):
            test = static_load_test(p, force=100.0)
            # a linear static solve: k_eq = F / delta equals k_c to round-off, with or
            # without a pantograph spring (the head is lifted clear of the wire)
            assert test.equivalent_stiffness_N_per_m == pytest.approx(p.k_c, rel=1e-12)
            assert test.natural_frequency_rad_s == pytest.approx((p.k_c / p.m_c) ** 0.5, rel=1e-12)
    with pytest.raises(ParameterError, match="force"):
        static_load_test(params, force=0.0)
