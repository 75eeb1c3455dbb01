"""One-sided turbulence spectra of the wind at the contact-wire height.

Every spectrum is a pure vectorised function of frequency with the same signature::

    S = spectrum(frequency, mean_wind_speed, std, height, roughness_length)

frequency f [Hz] (array), mean wind speed U [m/s], standard deviation sigma of the component
[m/s], height z [m], roughness length z0 [m]; S is the one-sided power spectral density
[m^2/s^2/Hz], so that int_0^inf S(f) df = sigma^2. Each form below is written in its
*normalised* shape f S / sigma^2 and checked to integrate to one (analytically in the tests);
where a source publishes it in friction-velocity units (Kaimal 1972, Davenport 1961), the
conversion to sigma is stated. A spectrum at U = 0 is identically zero (no turbulence).

Length scales
-------------
- :func:`en1991_length_scale`: L(z) = 300 m (z/200 m)^(0.67 + 0.05 ln z0), z >= z_min
  (EN 1991-1-4:2005 Annex B, Eq. B.1); used as the u length scale.
- :func:`vertical_length_scale`: L_w = 0.66 x 0.7 min(z, 60 m) (IEC 61400-1:2005 Annex B,
  Table B.1); the w integral scale near the ground grows with z (eddies are blocked by the
  ground), unlike the isotropic L_w = L_u / 2, which is 10 times too large at 5 m.

References
----------
- EN 1991-1-4:2005, Eurocode 1 Part 1-4, Annex B (B.1, B.2), Eqs. 4.4 and 4.7, Table 4.1.
- Kaimal, Wyngaard, Izumi, Cote (1972), Q. J. R. Meteorol. Soc. 98, 563-589,
  doi:10.1002/qj.49709841707.
- Davenport (1961), Q. J. R. Meteorol. Soc. 87, 194-211, doi:10.1002/qj.49708737208.
- Panofsky & McCormick (1960); Lumley & Panofsky (1964), The Structure of Atmospheric
  Turbulence; as quoted in Simiu & Scanlan (1996), Wind Effects on Structures, 3rd ed.,
  Sec. 2.3.
- von Karman (1948), PNAS 34, 530-539; constants 70.8, 283.2, 755.2 as in ESDU 85020.
- IEC 61400-1:2005, Annex B, Table B.1 (sigma_w / sigma_u = 0.5, L_w = 0.66 Lambda_1).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from pantodyn.errors import ParameterError

#: EN 1991-1-4 Table 4.1: (roughness length z0 [m], minimum height z_min [m]) of terrain
#: categories 0, I, II, III, IV.
EN1991_TERRAIN = ((0.003, 1.0), (0.01, 1.0), (0.05, 2.0), (0.3, 5.0), (1.0, 10.0))

#: Analytic integral of Kaimal's vertical form int_0^inf 2 / (1 + 5.3 n^(5/3)) dn
#: = 2 5.3^(-3/5) (3 pi / 5) / sin(3 pi / 5) = 1.4573 (sigma_w^2 / u*^2 implied by the form).
KAIMAL_VERTICAL_INTEGRAL = 2 * 5.3 ** (-0.6) * (0.6 * math.pi) / math.sin(0.6 * math.pi)

#: Davenport's form f S / (kappa U10^2) = 4 x^2 / (1 + x^2)^(4/3) integrates to
#: sigma_u^2 = 6 kappa U10^2; divided by 6 it is normalised to sigma_u^2.
DAVENPORT_LENGTH = 1200.0  # [m], Davenport (1961)


def _terrain_z_min(roughness_length: float) -> float:
    """z_min [m] of EN 1991-1-4 Table 4.1, interpolated linearly in ln z0 between the
    categories and held constant beyond them (assumption for z0 between categories)."""
    z0s = np.log([t[0] for t in EN1991_TERRAIN])
    zmins = [t[1] for t in EN1991_TERRAIN]
    return float(np.interp(math.log(roughness_length), z0s, zmins))


def en1991_length_scale(height: float, roughness_length: float) -> float:
    """Turbulent length scale L(z) of EN 1991-1-4 Annex B, Eq. (B.1) [m].

    L(z) = L_t (z / z_t)^alpha with L_t = 300 m, z_t = 200 m, alpha = 0.67 + 0.05 ln(z0)
    (z0 in m), for z >= z_min; L(z_min) below.

    Parameters
    ----------
    height : float
        Height z above ground [m].
    roughness_length : float
        Roughness length z0 [m].
    """
    z = max(height, _terrain_z_min(roughness_length))
    alpha = 0.67 + 0.05 * math.log(roughness_length)
    return 300.0 * (z / 200.0) ** alpha


def en1991_turbulence_intensity(height: float, roughness_length: float) -> float:
    """Turbulence intensity I_v = 1 / ln(z / z0) of EN 1991-1-4 Eq. (4.7) [-]
    (recommended k_I = 1, orography factor c_0 = 1, z >= z_min).

    Parameters
    ----------
    height : float
        Height z [m].
    roughness_length : float
        Roughness length z0 [m].
    """
    z = max(height, _terrain_z_min(roughness_length))
    return 1.0 / math.log(z / roughness_length)


def vertical_length_scale(height: float) -> float:
    """Integral length scale of the vertical turbulence, L_w = 0.66 Lambda_1 [m], with
    Lambda_1 = 0.7 min(z, 60 m) (IEC 61400-1:2005 Annex B, Table B.1).

    Parameters
    ----------
    height : float
        Height z [m].
    """
    return 0.66 * 0.7 * min(height, 60.0)


def log_law_speed_ratio(height: float, roughness_length: float, reference_height: float = 10.0) -> float:
    """U(reference_height) / U(height) of the logarithmic profile (EN 1991-1-4 Eq. 4.4) [-].

    Parameters
    ----------
    height, reference_height : float
        Heights [m]; both are raised to z_min of the terrain (EN 1991-1-4 Eq. 4.4).
    roughness_length : float
        Roughness length z0 [m].
    """
    zmin = _terrain_z_min(roughness_length)
    return math.log(max(reference_height, zmin) / roughness_length) / math.log(
        max(height, zmin) / roughness_length
    )


def _prepare(frequency, mean_wind_speed, std):
    f = np.abs(np.asarray(frequency, dtype=float))
    if not (math.isfinite(mean_wind_speed) and mean_wind_speed >= 0):
        raise ParameterError(
            f"mean_wind_speed = {mean_wind_speed!r}: out of range; allowed range [0, inf) [m/s]"
        )
    if not (math.isfinite(std) and std >= 0):
        raise ParameterError(f"std = {std!r}: out of range; allowed range [0, inf) [m/s]")
    return f, mean_wind_speed == 0 or std == 0


def kaimal_spectrum(frequency, mean_wind_speed, std, height, roughness_length=0.05):
    """Along-wind Kaimal-type spectrum of EN 1991-1-4 Annex B, Eq. (B.2) [m^2/s^2/Hz].

    f S / sigma^2 = 6.8 f_L / (1 + 10.2 f_L)^(5/3), f_L = f L(z) / U, L(z) from
    :func:`en1991_length_scale`. Normalised exactly: 6.8 / 10.2 x 3/2 = 1.

    Parameters
    ----------
    frequency : array
        Frequency f [Hz].
    mean_wind_speed : float
        Mean wind speed U [m/s].
    std : float
        Along-wind standard deviation sigma_u [m/s].
    height : float
        Height z [m].
    roughness_length : float
        Roughness length z0 [m].
    """
    f, zero = _prepare(frequency, mean_wind_speed, std)
    if zero:
        return np.zeros_like(f)
    time_scale = en1991_length_scale(height, roughness_length) / mean_wind_speed
    return std**2 * time_scale * 6.8 / (1.0 + 10.2 * f * time_scale) ** (5.0 / 3.0)


def von_karman_spectrum(frequency, mean_wind_speed, std, height, roughness_length=0.05):
    """Along-wind von Karman spectrum [m^2/s^2/Hz] (von Karman 1948; ESDU 85020 constants).

    f S / sigma^2 = 4 f_L / (1 + 70.8 f_L^2)^(5/6), f_L = f L_u / U with L_u = L(z) of
    EN 1991-1-4 Eq. (B.1). Analytic integral 4 sqrt(pi) Gamma(1/3) / (2 Gamma(5/6) sqrt(70.8))
    = 0.99986 (70.8 is the rounded 70.78 of the exact normalisation).

    Parameters
    ----------
    frequency : array
        Frequency f [Hz].
    mean_wind_speed : float
        Mean wind speed U [m/s].
    std : float
        Along-wind standard deviation sigma_u [m/s].
    height : float
        Height z [m].
    roughness_length : float
        Roughness length z0 [m].
    """
    f, zero = _prepare(frequency, mean_wind_speed, std)
    if zero:
        return np.zeros_like(f)
    time_scale = en1991_length_scale(height, roughness_length) / mean_wind_speed
    return std**2 * time_scale * 4.0 / (1.0 + 70.8 * (f * time_scale) ** 2) ** (5.0 / 6.0)


def davenport_spectrum(frequency, mean_wind_speed, std, height, roughness_length=0.05):
    """Along-wind Davenport spectrum, normalised to sigma_u^2 [m^2/s^2/Hz].

    Davenport (1961): f S / (kappa U10^2) = 4 x^2 / (1 + x^2)^(4/3), x = 1200 m f / U10, whose
    integral is 6 kappa U10^2 (kappa = surface drag coefficient). Normalisation used here
    (explicit): sigma_u^2 = 6 kappa U10^2, hence f S / sigma_u^2 = (2/3) x^2 / (1 + x^2)^(4/3),
    exactly unit area. The form is height independent and refers to the speed at 10 m:
    U10 = U ln(10 / z0) / ln(z / z0) (log law, EN 1991-1-4 Eq. 4.4). Note S(0) = 0: the
    Davenport spectrum has no energy at zero frequency.

    Parameters
    ----------
    frequency : array
        Frequency f [Hz].
    mean_wind_speed : float
        Mean wind speed U at the height z [m/s].
    std : float
        Along-wind standard deviation sigma_u [m/s].
    height : float
        Height z [m] (only to convert U to U10).
    roughness_length : float
        Roughness length z0 [m].
    """
    f, zero = _prepare(frequency, mean_wind_speed, std)
    if zero:
        return np.zeros_like(f)
    u10 = mean_wind_speed * log_law_speed_ratio(height, roughness_length)
    time_scale = DAVENPORT_LENGTH / u10
    x = f * time_scale
    return std**2 * time_scale * (2.0 / 3.0) * x / (1.0 + x**2) ** (4.0 / 3.0)


def kaimal_vertical_spectrum(frequency, mean_wind_speed, std, height, roughness_length=0.05):
    """Vertical Kaimal spectrum (Kaimal et al. 1972, neutral surface layer) [m^2/s^2/Hz].

    Published: f S_w / u*^2 = 2 n / (1 + 5.3 n^(5/3)), n = f z / U. Its integral is
    :data:`KAIMAL_VERTICAL_INTEGRAL` = 1.4573 u*^2; normalised explicitly here:
    f S_w / sigma_w^2 = (2 / 1.4573) n / (1 + 5.3 n^(5/3)).

    Parameters
    ----------
    frequency : array
        Frequency f [Hz].
    mean_wind_speed : float
        Mean wind speed U [m/s].
    std : float
        Vertical standard deviation sigma_w [m/s].
    height : float
        Height z [m].
    roughness_length : float
        Unused (surface-layer similarity in z); accepted for the common signature [m].
    """
    f, zero = _prepare(frequency, mean_wind_speed, std)
    if zero:
        return np.zeros_like(f)
    time_scale = height / mean_wind_speed
    n = f * time_scale
    return std**2 * time_scale * (2.0 / KAIMAL_VERTICAL_INTEGRAL) / (1.0 + 5.3 * n ** (5.0 / 3.0))


def von_karman_vertical_spectrum(frequency, mean_wind_speed, std, height, roughness_length=0.05):
    """Vertical von Karman spectrum [m^2/s^2/Hz] (ESDU 85020 form).

    f S_w / sigma_w^2 = 4 f_w (1 + 755.2 f_w^2) / (1 + 283.2 f_w^2)^(11/6), f_w = f L_w / U,
    L_w from :func:`vertical_length_scale`. Analytic integral 0.99986.

    Parameters
    ----------
    frequency : array
        Frequency f [Hz].
    mean_wind_speed : float
        Mean wind speed U [m/s].
    std : float
        Vertical standard deviation sigma_w [m/s].
    height : float
        Height z [m].
    roughness_length : float
        Unused; accepted for the common signature [m].
    """
    f, zero = _prepare(frequency, mean_wind_speed, std)
    if zero:
        return np.zeros_like(f)
    time_scale = vertical_length_scale(height) / mean_wind_speed
    fw2 = (f * time_scale) ** 2
    return std**2 * time_scale * 4.0 * (1.0 + 755.2 * fw2) / (1.0 + 283.2 * fw2) ** (11.0 / 6.0)


def panofsky_vertical_spectrum(frequency, mean_wind_speed, std, height, roughness_length=0.05):
    """Vertical Panofsky spectrum (Panofsky & McCormick 1960; Lumley & Panofsky 1964)
    [m^2/s^2/Hz].

    Published: f S_w / u*^2 = 6 n / (1 + 4 n)^2, n = f z / U, integral 1.5 u*^2 (the
    sigma_w^2 = 1.5 u*^2 it implies); normalised: f S_w / sigma_w^2 = 4 n / (1 + 4 n)^2, exactly
    unit area. Its high-frequency tail falls as f^-2, not the inertial-subrange f^-5/3.

    Parameters
    ----------
    frequency : array
        Frequency f [Hz].
    mean_wind_speed : float
        Mean wind speed U [m/s].
    std : float
        Vertical standard deviation sigma_w [m/s].
    height : float
        Height z [m].
    roughness_length : float
        Unused; accepted for the common signature [m].
    """
    f, zero = _prepare(frequency, mean_wind_speed, std)
    if zero:
        return np.zeros_like(f)
    time_scale = height / mean_wind_speed
    return std**2 * time_scale * 4.0 / (1.0 + 4.0 * f * time_scale) ** 2


#: Along-wind spectra by name.
ALONG_WIND_SPECTRUM_FUNCTIONS: dict[str, Callable] = {
    "kaimal": kaimal_spectrum,
    "von_karman": von_karman_spectrum,
    "davenport": davenport_spectrum,
}
#: Vertical spectra by name.
VERTICAL_SPECTRUM_FUNCTIONS: dict[str, Callable] = {
    "kaimal": kaimal_vertical_spectrum,
    "von_karman": von_karman_vertical_spectrum,
    "panofsky": panofsky_vertical_spectrum,
}


def along_wind_psd(wind) -> Callable[[np.ndarray], np.ndarray]:
    """The u spectrum chosen by ``wind.spectrum`` as a function f [Hz] -> S_u [m^2/s^2/Hz].

    Parameters
    ----------
    wind : WindParameters
        Wind description (U, I, z, z0, spectrum).
    """
    func = ALONG_WIND_SPECTRUM_FUNCTIONS[wind.spectrum]
    args = (wind.mean_wind_speed, wind.along_wind_std, wind.height, wind.roughness_length)
    return lambda f: func(f, *args)


def vertical_wind_psd(wind) -> Callable[[np.ndarray], np.ndarray]:
    """The w spectrum chosen by ``wind.vertical_spectrum`` as f [Hz] -> S_w [m^2/s^2/Hz].

    Parameters
    ----------
    wind : WindParameters
        Wind description (U, I, sigma_w / sigma_u, z, z0, vertical_spectrum).
    """
    func = VERTICAL_SPECTRUM_FUNCTIONS[wind.vertical_spectrum]
    args = (wind.mean_wind_speed, wind.vertical_wind_std, wind.height, wind.roughness_length)
    return lambda f: func(f, *args)


def integrate_psd(frequency, psd) -> float:
    """Variance int_0^inf S(f) df of a one-sided PSD sampled on a positive grid [unit^2].

    Trapezoidal rule in ln f (int f S d ln f, accurate on a log-spaced grid) between the first
    and last frequency, plus power-law extrapolation of both ends: with the local log-log
    slope p of the two end points, the tails add f0 S0 / (p0 + 1) below the grid (needs
    p0 > -1) and -fN SN / (pN + 1) above it (needs pN < -1; -5/3 for Kaimal and von Karman,
    -2 for Panofsky). A tail whose slope makes the integral diverge raises ParameterError.

    Parameters
    ----------
    frequency : array, shape (n,)
        Strictly increasing positive frequencies [Hz].
    psd : array, shape (n,)
        One-sided PSD at those frequencies [unit^2/Hz].
    """
    f = np.asarray(frequency, dtype=float)
    s = np.asarray(psd, dtype=float)
    if f.ndim != 1 or f.shape != s.shape or f.size < 3 or np.any(f <= 0) or np.any(np.diff(f) <= 0):
        raise ParameterError("frequency: must be a strictly increasing positive grid of >= 3 points [Hz]")
    ln_f = np.log(f)
    body = float(np.trapezoid(f * s, ln_f))
    tails = 0.0
    if s[0] > 0 and s[1] > 0:
        p0 = (math.log(s[1]) - math.log(s[0])) / (ln_f[1] - ln_f[0])
        if p0 <= -1:
            raise ParameterError(f"psd: low-frequency slope {p0:.3g} <= -1 diverges; extend the grid down")
        tails += f[0] * s[0] / (p0 + 1)
    if s[-1] > 0 and s[-2] > 0:
        p1 = (math.log(s[-1]) - math.log(s[-2])) / (ln_f[-1] - ln_f[-2])
        if p1 >= -1:
            raise ParameterError(f"psd: high-frequency slope {p1:.3g} >= -1 diverges; extend the grid up")
        tails += -f[-1] * s[-1] / (p1 + 1)
    return body + tails
