"""Stiffness degradation (paper Section 3.2, Eqs. 10-11) against the paper's Table 2 and closed forms."""

import math

import numpy as np
import pytest

from pantodyn.degradation import (
    CallableDegradation,
    ConstantStiffness,
    ExponentialDegradation,
    LinearDegradation,
    TabulatedDegradation,
    degradation_history,
    degraded_stiffness,
    equivalent_age,
    equivalent_stiffness,
    natural_frequency,
    stiffness_loss_percent,
)
from pantodyn.errors import ParameterError

LOSSES = np.array([0.0, 10.0, 20.0, 30.0])


def test_table2_stiffness_and_natural_frequency():
    k = degraded_stiffness(1200.0, LOSSES)
    # k_c column of Table 2 is exact arithmetic: only round-off may differ.
    np.testing.assert_allclose(k, [1200, 1080, 960, 840], rtol=1e-15)
    # omega_n column is printed to 2 decimals with m = 1.5 kg (28.28 rad/s at 1200 N/m):
    # agreement within half a unit of the last printed digit.
    np.testing.assert_allclose(natural_frequency(k, 1.5), [28.28, 26.83, 25.30, 23.66], atol=0.005)
    np.testing.assert_allclose(stiffness_loss_percent(1200.0, k), LOSSES, atol=1e-12)


def test_equivalent_stiffness_is_force_over_deflection():
    # Eq. (10), exact division: round-off only.
    assert equivalent_stiffness(120.0, 0.1) == pytest.approx(1200.0, rel=1e-15)
    np.testing.assert_allclose(equivalent_stiffness([100.0, 50.0], [0.1, 0.05]), [1000.0, 1000.0], rtol=1e-15)


@pytest.mark.parametrize(
    "call",
    [
        lambda: degraded_stiffness(1200.0, 100.0),  # loss >= 100 % is not a stiffness
        lambda: degraded_stiffness(1200.0, -1.0),
        lambda: degraded_stiffness(0.0, 10.0),
        lambda: natural_frequency(1200.0, 0.0),
        lambda: equivalent_stiffness(1.0, 0.0),
        lambda: ConstantStiffness(stiffness_loss=100.0),
        lambda: LinearDegradation(loss_rate=-0.1),
        lambda: ExponentialDegradation(decay_rate=float("nan")),
        lambda: LinearDegradation(acceleration_factor=-1.0),
        lambda: degradation_history("linaer"),
        lambda: TabulatedDegradation(time=[1.0, 2.0], stiffness_table=[1200.0, 1100.0]),  # must start at 0
        lambda: TabulatedDegradation(time=[0.0, 2.0], stiffness_table=[1200.0, -1.0]),
        lambda: LinearDegradation()(-1.0),  # negative time
    ],
)
def test_bad_input_raises_parameter_error(call):
    with pytest.raises(ParameterError):
        call()


def test_loss_message_names_parameter_and_range():
    with pytest.raises(ParameterError, match=r"loss_percent = 100.0: out of range; allowed range \[0, 100\) \[%\]"):
        degraded_stiffness(1200.0, 100.0)


def test_linear_and_exponential_reach_the_final_loss():
    for kind in ("linear", "exponential"):
        h = degradation_history(kind, initial_stiffness=1200.0, final_loss=30.0, duration=100.0)
        # log1p / division only: round-off.
        assert h(100.0) == pytest.approx(840.0, rel=1e-12)
        assert h(0.0) == pytest.approx(1200.0, rel=1e-15)
        assert h.loss_percent(100.0) == pytest.approx(30.0, rel=1e-12)
    # linear is linear at mid-life; exponential is geometric (k(50)^2 = k0 k(100))
    assert degradation_history("linear", final_loss=30.0, duration=100.0)(50.0) == pytest.approx(1020.0, rel=1e-14)
    e = degradation_history("exponential", final_loss=30.0, duration=100.0)
    assert e(50.0) ** 2 == pytest.approx(1200.0 * 840.0, rel=1e-13)


def test_histories_are_vectorised_and_keep_shape():
    t = np.linspace(0.0, 100.0, 12).reshape(3, 4)
    for h in (
        ConstantStiffness(stiffness_loss=20.0),
        LinearDegradation(loss_rate=0.3),
        ExponentialDegradation(decay_rate=1e-3),
        TabulatedDegradation(time=[0.0, 100.0], stiffness_table=[1200.0, 900.0]),
        CallableDegradation(function=lambda a: 1200.0 - a),
    ):
        k = h(t)
        assert k.shape == t.shape
        np.testing.assert_allclose(k.ravel(), [h(x) for x in t.ravel()], rtol=1e-15)


def test_acceleration_factor_scales_the_degradation_rate():
    base = LinearDegradation(loss_rate=0.1)
    fast = base.with_acceleration(3.0)
    t = np.array([0.0, 10.0, 40.0])
    # k_AF(t) = h(AF t) exactly (definition), for parametric and user-defined histories alike.
    np.testing.assert_allclose(fast(t), base(3.0 * t), rtol=1e-15)
    user = CallableDegradation(function=lambda a: 1200.0 * np.exp(-1e-3 * a), acceleration_factor=2.0)
    np.testing.assert_allclose(user(t), 1200.0 * np.exp(-2e-3 * t), rtol=1e-14)
    # initial slope: dk/dt = -AF * r * k0 / 100
    h = 1e-6
    slope = (fast(h) - fast(0.0)) / h
    assert slope == pytest.approx(-3.0 * 0.1 * 1200.0 / 100.0, rel=1e-6)  # linear: FD exact up to round-off ~1e-9
    # a constant history is unaffected
    c = ConstantStiffness(stiffness_loss=10.0, acceleration_factor=5.0)
    assert c(50.0) == pytest.approx(1080.0, rel=1e-15)


def test_linear_history_is_capped():
    h = LinearDegradation(loss_rate=1.0, max_loss=90.0)
    assert h(1000.0) == pytest.approx(120.0, rel=1e-14)


def test_tabulated_history_interpolates_and_refuses_to_extrapolate():
    h = TabulatedDegradation(time=[0.0, 10.0, 20.0], stiffness_table=[1200.0, 1100.0, 900.0])
    assert h(15.0) == pytest.approx(1000.0, rel=1e-15)
    with pytest.raises(ParameterError, match="beyond the table"):
        h(25.0)
    with pytest.raises(ParameterError, match="beyond the table"):
        h.with_acceleration(2.0)(15.0)  # equivalent age 30 s


def test_callable_history_output_is_checked():
    with pytest.raises(ParameterError, match="stiffness"):
        CallableDegradation(function=lambda a: 1200.0 - a)(2000.0)


def test_equivalent_age_of_a_time_varying_acceleration():
    t = np.linspace(0.0, 10.0, 11)
    af = 1.0 + 0.5 * t  # linear AF: trapezoid is exact, a(t) = t + t^2/4
    np.testing.assert_allclose(equivalent_age(t, af), t + t**2 / 4, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(equivalent_age(t, 2.0), 2.0 * t, rtol=1e-15)
    assert math.isclose(float(equivalent_age([0.0, 1.0], [1.0, 1.0])[-1]), 1.0)
