"""Turbulence spectra of pantodyn.wind: normalisation, tails, length scales."""

import math

import numpy as np
import pytest
from scipy.special import gamma

from pantodyn.wind import (
    ALONG_WIND_SPECTRUM_FUNCTIONS,
    VERTICAL_SPECTRUM_FUNCTIONS,
    en1991_length_scale,
    en1991_turbulence_intensity,
    integrate_psd,
    kaimal_vertical_spectrum,
)
from pantodyn.wind.spectra import KAIMAL_VERTICAL_INTEGRAL

ALL = [("along", n, f) for n, f in ALONG_WIND_SPECTRUM_FUNCTIONS.items()] + [
    ("vertical", n, f) for n, f in VERTICAL_SPECTRUM_FUNCTIONS.items()
]
IDS = [f"{c}-{n}" for c, n, _ in ALL]

#: Integration grid: 1e-6 Hz to 1 kHz, 300 points per decade, trapezoid in ln f, plus the
#: power-law tails of integrate_psd (slope from the two end points). At 1e-6 Hz every
#: spectrum is flat (or ~f for Davenport) and at 1 kHz in its power-law tail, so the tails
#: are exact to O(grid step); the quadrature error on this grid is < 1e-5 (see the analytic
#: test below), far inside the 2 % the issue asks for.
GRID = np.logspace(-6, 3, 2701)

#: Analytic integrals of the normalised forms f S / sigma^2 (Beta-function integrals):
#: von Karman u: 4 sqrt(pi) Gamma(1/3) / (2 Gamma(5/6) sqrt(70.8));
#: von Karman w: 4 / sqrt(283.2) [B(1/2, 4/3) + (755.2/283.2) B(3/2, 1/3)] / 2;
#: the others are 1 by construction (6.8/10.2 x 3/2; (2/3) x 3/2; 4/4; explicit 1/1.4573).
ANALYTIC = {
    ("along", "kaimal"): 1.0,
    ("along", "von_karman"): 4 * math.sqrt(math.pi) * gamma(1 / 3) / (2 * gamma(5 / 6) * math.sqrt(70.8)),
    ("along", "davenport"): 1.0,
    ("vertical", "kaimal"): 1.0,
    ("vertical", "von_karman"): 4
    / math.sqrt(283.2)
    * 0.5
    * (
        math.sqrt(math.pi) * gamma(4 / 3) / gamma(11 / 6)
        + (755.2 / 283.2) * 0.5 * math.sqrt(math.pi) * gamma(1 / 3) / gamma(11 / 6)
    ),
    ("vertical", "panofsky"): 1.0,
}


@pytest.mark.parametrize("component,name,func", ALL, ids=IDS)
@pytest.mark.parametrize("speed,intensity,height,z0", [(20.0, 0.15, 10.0, 0.05), (8.0, 0.3, 5.5, 0.3), (35.0, 0.1, 30.0, 0.01)])
def test_spectrum_integrates_to_variance(component, name, func, speed, intensity, height, z0):
    # the acceptance criterion: int S df = sigma^2 within 2 %
    sigma = intensity * speed
    variance = integrate_psd(GRID, func(GRID, speed, sigma, height, z0))
    assert variance == pytest.approx(sigma**2, rel=0.02)
    # and, much tighter, the analytic integral of the published constants (0.99986 for
    # both von Karman forms, 1 otherwise): 1e-5 is 40 times the largest quadrature error
    # measured on this grid (2.5e-7) and 14 times smaller than the von Karman deficit, so a
    # wrong constant or exponent in any form fails
    assert variance / sigma**2 == pytest.approx(ANALYTIC[(component, name)], rel=1e-5)


def test_kaimal_vertical_published_form_integral():
    # Kaimal (1972) publishes f S_w / u*^2 = 2 n / (1 + 5.3 n^(5/3)); its integral 1.4573 is the
    # normalisation used. Integrate the published form on n = f z / U with U = z = 1.
    n = GRID
    published = 2.0 / (1.0 + 5.3 * n ** (5.0 / 3.0))
    assert integrate_psd(n, published) == pytest.approx(KAIMAL_VERTICAL_INTEGRAL, rel=1e-4)
    assert KAIMAL_VERTICAL_INTEGRAL == pytest.approx(1.4573, abs=1e-4)
    # and the module's spectrum is the published one divided by it (sigma_w = u* here)
    s = kaimal_vertical_spectrum(n, 1.0, 1.0, 1.0)
    np.testing.assert_allclose(s * KAIMAL_VERTICAL_INTEGRAL, published, rtol=1e-12)


@pytest.mark.parametrize(
    "component,name,func,slope",
    [(c, n, f, -2.0 if n == "panofsky" else -5.0 / 3.0) for c, n, f in ALL],
    ids=IDS,
)
def test_high_frequency_tail(component, name, func, slope):
    # inertial subrange S ~ f^(-5/3) (Kolmogorov); Panofsky's form falls as f^-2. Measured
    # between 100 Hz and 1 kHz, far above every peak (f z / U >> 1): the next term of the
    # expansion changes the local slope by < 1 %.
    f = np.array([100.0, 1000.0])
    s = func(f, 20.0, 3.0, 10.0, 0.05)
    measured = np.log(s[1] / s[0]) / np.log(10.0)
    assert measured == pytest.approx(slope, rel=0.01)


@pytest.mark.parametrize("component,name,func", ALL, ids=IDS)
def test_zero_wind_and_symmetry(component, name, func):
    f = np.array([-1.0, 0.0, 1.0])
    assert np.all(func(f, 0.0, 0.0, 10.0, 0.05) == 0.0)
    s = func(f, 15.0, 2.0, 10.0, 0.05)
    assert s[0] == s[2] and np.all(np.isfinite(s)) and np.all(s >= 0)


def test_en1991_length_scale_and_intensity():
    # EN 1991-1-4 Eq. (B.1): L(z) = 300 (z / 200)^(0.67 + 0.05 ln z0); at z = 200 m it is 300 m
    # for every roughness (the reference point of the law)
    for z0 in (0.003, 0.05, 1.0):
        assert en1991_length_scale(200.0, z0) == pytest.approx(300.0, rel=1e-12)
    # below z_min (2 m for category II, Table 4.1) the value at z_min is used
    assert en1991_length_scale(1.0, 0.05) == en1991_length_scale(2.0, 0.05)
    assert en1991_length_scale(3.0, 0.05) < en1991_length_scale(10.0, 0.05)
    # Eq. (4.7): I = 1 / ln(z / z0): the default turbulence intensity 0.21 is this value at
    # the default height 5.5 m and z0 = 0.05 m (1 / ln 110 = 0.2127), rounded
    assert en1991_turbulence_intensity(5.5, 0.05) == pytest.approx(1 / math.log(110.0), rel=1e-12)
    assert round(en1991_turbulence_intensity(5.5, 0.05), 2) == 0.21


def test_integrate_psd_rejects_divergent_tails():
    from pantodyn.errors import ParameterError

    f = np.logspace(-2, 2, 50)
    with pytest.raises(ParameterError, match="high-frequency slope"):
        integrate_psd(f, f**-0.5)
    with pytest.raises(ParameterError, match="low-frequency slope"):
        integrate_psd(f, f**-1.5)
