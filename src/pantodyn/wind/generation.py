"""Stationary zero-mean Gaussian series with a target one-sided PSD (spectral representation).

Single point (:func:`gaussian_series`)
    x(t_m) = sum_k [A_k cos(2 pi f_k t_m) + B_k sin(2 pi f_k t_m)], f_k = k / (N dt),
    A_k, B_k independent N(0, S(f_k) df), df = 1 / (N dt), evaluated with one inverse real
    FFT (Shinozuka & Deodatis 1991, Appl. Mech. Rev. 44(4), doi:10.1115/1.3119501, with
    Gaussian rather than fixed amplitudes so that the series is exactly Gaussian and its
    periodogram chi-square distributed). The DC bin (zero mean) and, for even N, the Nyquist
    bin are left empty. The series is periodic with period N dt (a property of the FFT
    method); its variance is sum_k S(f_k) df, i.e. the PSD integral over
    [df / 2, f_Nyquist], the content below 1 / (2 N dt) and above Nyquist is not represented.

Many points along a line (:func:`coherent_gaussian_series`)
    Same PSD at every node, real (zero-phase) Davenport coherence between nodes i, j:
    coh(f, dx) = exp(-C f |x_i - x_j| / U) (Davenport 1962, Proc. ICE 23, 1962; Simiu &
    Scanlan 1996 Sec. 2.3). The cross-spectral matrix per frequency is S(f) R(f) with
    R_ij = exp(-a |x_i - x_j|), a = C f / U [1/m]. For nodes sorted along the line this
    exponential kernel is the covariance of a Gauss-Markov (AR(1)) chain, so its Cholesky
    factor is known in closed form (L_ij = sqrt(1 - rho_j^2) prod_{k=j+1..i} rho_k,
    rho_k = exp(-a (x_k - x_{k-1})), rho_1 := 0) and L xi is the recursion
    z_1 = xi_1, z_i = rho_i z_{i-1} + sqrt(1 - rho_i^2) xi_i, applied to all frequencies at
    once. Exact (no coarse grid, no interpolation), cost O(n_nodes n_freq) for the
    coefficients plus one inverse FFT per node, O(n_nodes N log N) in total, memory
    O(n_freq) beyond the (n_nodes, N) output; 1000 nodes x 2^14 samples take well under a
    second. A general (non-exponential) coherence would need a dense Cholesky or eigen
    decomposition per frequency, O(n_nodes^3 n_freq): not provided.

Reproducibility: every function takes ``seed`` (int, SeedSequence or None) and draws from
``numpy.random.default_rng(seed)`` in a fixed order (node by node in ascending position,
the real then the imaginary parts of all frequencies), so the same seed gives the same
series bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator

import numpy as np

from pantodyn.errors import ParameterError


def _check_grid(n_samples: int, time_step: float) -> None:
    if not (isinstance(n_samples, (int, np.integer)) and n_samples >= 4):
        raise ParameterError(f"n_samples = {n_samples!r}: out of range; allowed range [4, inf) [-]")
    if not (np.isfinite(time_step) and time_step > 0):
        raise ParameterError(f"time_step = {time_step!r}: out of range; allowed range (0, inf) [s]")


def rfft_frequencies(n_samples: int, time_step: float) -> np.ndarray:
    """Frequencies f_k = k / (N dt), k = 0..N//2, of the real FFT grid [Hz].

    Parameters
    ----------
    n_samples : int
        Number of samples N [-].
    time_step : float
        Sampling interval dt [s].
    """
    _check_grid(n_samples, time_step)
    return np.fft.rfftfreq(n_samples, time_step)


def _amplitudes(psd: Callable, n_samples: int, time_step: float) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies [Hz] and standard deviations sqrt(S df) of A_k, B_k [unit]."""
    f = rfft_frequencies(n_samples, time_step)
    s = np.asarray(psd(f), dtype=float)
    if s.shape != f.shape or not np.all(np.isfinite(s)) or np.any(s < 0):
        raise ParameterError("psd: must return finite, non-negative values of the shape of its input [unit^2/Hz]")
    df = 1.0 / (n_samples * time_step)
    amp = np.sqrt(s * df)
    amp[0] = 0.0  # zero mean
    if n_samples % 2 == 0:
        amp[-1] = 0.0  # Nyquist bin: left empty (no sine term exists there)
    return f, amp


def _to_series(coefficients: np.ndarray, n_samples: int) -> np.ndarray:
    # irfft(c)[m] = (1/N) [c_0 + 2 Re sum_k c_k e^{i 2 pi k m / N}]; c_k = (N/2) (A_k - i B_k)
    return np.fft.irfft(coefficients * (0.5 * n_samples), n=n_samples)


def _standard_complex(rng: np.random.Generator, n: int) -> np.ndarray:
    xi = rng.standard_normal((2, n))
    return xi[0] - 1j * xi[1]


def gaussian_series(
    psd: Callable[[np.ndarray], np.ndarray],
    n_samples: int,
    time_step: float,
    seed=None,
) -> np.ndarray:
    """Zero-mean stationary Gaussian series with one-sided PSD ``psd`` (module docstring).

    Parameters
    ----------
    psd : callable
        Vectorised one-sided PSD f [Hz] -> S(f) [unit^2/Hz].
    n_samples : int
        Number of samples N [-].
    time_step : float
        Sampling interval dt [s]; samples at t_m = m dt.
    seed : int, SeedSequence or None
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    ndarray, shape (N,)
        The series [unit].
    """
    _, amp = _amplitudes(psd, n_samples, time_step)
    rng = np.random.default_rng(seed)
    return _to_series(amp * _standard_complex(rng, amp.size), n_samples)


def markov_chain_coefficients(
    positions_sorted: np.ndarray, decay_rate, innovations: Iterable[np.ndarray]
) -> Iterator[np.ndarray]:
    """Apply the closed-form Cholesky factor of R_ij = exp(-a |x_i - x_j|) (module docstring).

    Yields z_i = rho_i z_{i-1} + sqrt(1 - rho_i^2) xi_i node by node, which has
    cov(z_i, z_j) = exp(-a |x_i - x_j|) cov(xi) for independent, identically distributed
    innovations xi_i.

    Parameters
    ----------
    positions_sorted : array, shape (n,)
        Node positions in ascending order [m].
    decay_rate : float or array
        a = C f / U, per frequency if an array [1/m].
    innovations : iterable of arrays
        xi_1 .. xi_n, each broadcastable with ``decay_rate``.
    """
    gaps = np.diff(np.asarray(positions_sorted, dtype=float))
    a = np.asarray(decay_rate, dtype=float)
    z = None
    for i, xi in enumerate(innovations):
        if i == 0:
            z = xi
        else:
            rho = np.exp(-a * gaps[i - 1])
            z = rho * z + np.sqrt(-np.expm1(-2.0 * a * gaps[i - 1])) * xi
        yield z


def coherent_gaussian_series(
    psd: Callable[[np.ndarray], np.ndarray],
    positions,
    n_samples: int,
    time_step: float,
    *,
    coherence_decay: float,
    mean_wind_speed: float,
    seed=None,
) -> np.ndarray:
    """Series at nodes along a line with Davenport coherence exp(-C f dx / U) (module docstring).

    Parameters
    ----------
    psd : callable
        One-sided PSD f [Hz] -> S(f) [unit^2/Hz], the same at every node (assumption: a
        horizontal wire at constant height, sag ignored).
    positions : array, shape (n_nodes,)
        Node positions along the wire [m], any order (duplicates allowed: fully coherent).
    n_samples : int
        Number of samples N [-].
    time_step : float
        Sampling interval dt [s].
    coherence_decay : float
        Davenport decay constant C [-].
    mean_wind_speed : float
        Mean wind speed U [m/s] (> 0).
    seed : int, SeedSequence or None
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    ndarray, shape (n_nodes, N)
        The series at each node, in the order of ``positions`` [unit].
    """
    x = np.asarray(positions, dtype=float)
    if x.ndim != 1 or x.size < 1 or not np.all(np.isfinite(x)):
        raise ParameterError("positions: must be a non-empty 1-D array of finite values [m]")
    if not (np.isfinite(coherence_decay) and coherence_decay > 0):
        raise ParameterError(f"coherence_decay = {coherence_decay!r}: out of range; allowed range (0, inf) [-]")
    if not (np.isfinite(mean_wind_speed) and mean_wind_speed > 0):
        raise ParameterError(f"mean_wind_speed = {mean_wind_speed!r}: out of range; allowed range (0, inf) [m/s]")
    f, amp = _amplitudes(psd, n_samples, time_step)
    order = np.argsort(x, kind="stable")
    rng = np.random.default_rng(seed)
    innovations = (_standard_complex(rng, f.size) for _ in order)
    out = np.empty((x.size, n_samples))
    chain = markov_chain_coefficients(x[order], coherence_decay * f / mean_wind_speed, innovations)
    for node, z in zip(order, chain):
        out[node] = _to_series(amp * z, n_samples)
    return out
