"""Contact-force indicators shared by every model (ROM, finite-element, measured data).

One function, :func:`contact_force_indicators`, turns a contact-force record into the
quantities a current-collection assessment reports (EN 50318 / EN 50367 practice) and the
framework paper's contact-loss probability and contact reliability (Eqs. 7-8).
"""

from __future__ import annotations

import functools

from dataclasses import asdict, dataclass

import numpy as np
from scipy import signal, special

from pantodyn.errors import ParameterError

#: Cut-off of the low-pass filter the standards apply before the statistics [Hz]
#: (EN 50318 / EN 50317 assess the contact force in 0-20 Hz).
STANDARD_LOWPASS_HZ = 20.0

#: Order of the zero-phase Butterworth low-pass filter (applied forward and backward, so the
#: effective order is twice this). Assumption: EN 50318 names the 20 Hz band but not the
#: filter; a 4th-order Butterworth run zero-phase keeps the mean and introduces no lag.
LOWPASS_ORDER = 4


@dataclass(frozen=True)
class ContactForceIndicators:
    """Statistics of a contact-force record; all forces in newtons.

    Attributes
    ----------
    mean_contact_force_N : float
        Mean contact force F_m [N].
    contact_force_sd_N : float
        Standard deviation sigma of the contact force [N].
    stat_max_N, stat_min_N : float
        Statistical extremes F_m + 3 sigma and F_m - 3 sigma [N].
    actual_max_N, actual_min_N : float
        Largest and smallest value of the (filtered, windowed) record [N].
    p_contact_loss : float
        P(F_int <= 0) as the fraction of the record with F_int <= 0 (paper Eq. 7) [-].
    p_contact_loss_gaussian : float
        P(F_int <= 0) from the Gaussian closed form Phi(-F_m / sigma) [-].
    r_contact : float
        R_contact = 1 - p_contact_loss (paper Eq. 8) [-].
    contact_loss_percent : float
        Percentage of time without contact, counted on the *unfiltered* force as EN 50318
        counts contact loss [%].
    n_contact_loss_events : int
        Number of transitions from contact (F > 0) to loss (F <= 0), unfiltered record [-].
    duration_s : float
        Length of the analysed window [s].
    lowpass_hz : float or None
        Cut-off of the low-pass filter applied before the statistics, None if unfiltered [Hz].
    """

    mean_contact_force_N: float
    contact_force_sd_N: float
    stat_max_N: float
    stat_min_N: float
    actual_max_N: float
    actual_min_N: float
    p_contact_loss: float
    p_contact_loss_gaussian: float
    r_contact: float
    contact_loss_percent: float
    n_contact_loss_events: int
    duration_s: float
    lowpass_hz: float | None

    def to_dict(self) -> dict:
        """Plain dict with the JSON keys used by every pantodyn command."""
        return asdict(self)


def lowpass(force: np.ndarray, sample_rate: float, cutoff_hz: float = STANDARD_LOWPASS_HZ) -> np.ndarray:
    """Zero-phase Butterworth low-pass filter of a uniformly sampled record.

    Parameters
    ----------
    force : array
        Uniformly sampled signal (any unit).
    sample_rate : float
        Sampling rate [Hz].
    cutoff_hz : float
        Cut-off frequency [Hz]; must be below the Nyquist frequency.
    """
    if not 0 < cutoff_hz < 0.5 * sample_rate:
        raise ParameterError(
            f"lowpass_hz = {cutoff_hz!r}: out of range; allowed range (0, {0.5 * sample_rate:g}) [Hz] "
            "(below the Nyquist frequency of the record)"
        )
    sos = _butterworth(float(cutoff_hz), float(sample_rate)).copy()
    return signal.sosfiltfilt(sos, np.asarray(force, dtype=float))


@functools.lru_cache(maxsize=64)
def _butterworth(cutoff_hz: float, sample_rate: float) -> np.ndarray:
    """Second-order sections of the low-pass (designed once per cut-off and rate)."""
    sos = signal.butter(LOWPASS_ORDER, cutoff_hz, btype="low", fs=sample_rate, output="sos")
    sos.flags.writeable = False
    return sos


def contact_force_indicators(
    time: np.ndarray,
    force: np.ndarray,
    *,
    lowpass_hz: float | None = None,
    window: tuple[float, float] | None = None,
) -> ContactForceIndicators:
    """Indicators of a contact-force record (paper Eqs. 7-8; EN 50318 statistics).

    Parameters
    ----------
    time : array, shape (n,)
        Uniformly spaced sample times [s].
    force : array, shape (n,)
        Contact force F_int(t) [N]; positive in compression (contact).
    lowpass_hz : float, optional
        If given, the force is low-pass filtered (zero phase) at this cut-off before the
        statistics [Hz]; the standards use 20 Hz (:data:`STANDARD_LOWPASS_HZ`). The filter
        runs on the whole record, then the window is cut, so the window edges carry no
        filter transient.
    window : (start, end), optional
        Analysis window in time [s]; statistics use samples with start <= t <= end.

    Returns
    -------
    ContactForceIndicators
        Mean, SD, statistical and actual extremes, P(F_int <= 0) as a time fraction and by
        the Gaussian closed form, R_contact, percentage of time without contact and the
        number of contact-loss events.
    """
    time = np.asarray(time, dtype=float)
    raw = np.asarray(force, dtype=float)
    if time.ndim != 1 or raw.shape != time.shape or time.size < 2:
        raise ParameterError("force: must be a 1-D record of the same length as time (at least 2 samples)")
    if not (np.all(np.isfinite(raw)) and np.all(np.isfinite(time))):
        raise ParameterError("force: must be finite everywhere; allowed range any finite value [N]")
    steps = np.diff(time)
    if np.any(steps <= 0) or np.ptp(steps) > 1e-6 * steps.mean():
        raise ParameterError("time: must be strictly increasing and uniformly spaced [s]")
    filtered = raw if lowpass_hz is None else lowpass(raw, 1.0 / steps.mean(), lowpass_hz)

    mask = np.ones_like(time, dtype=bool)
    if window is not None:
        start, end = window
        if not (start < end and start <= time[-1] and end >= time[0]):
            raise ParameterError(
                f"window = {window!r}: must satisfy start < end and overlap the record "
                f"[{time[0]:g}, {time[-1]:g}] s"
            )
        mask = (time >= start) & (time <= end)
        if mask.sum() < 2:
            raise ParameterError(f"window = {window!r}: holds fewer than 2 samples of the record")
    f = filtered[mask]
    r = raw[mask]

    mean = float(f.mean())
    sd = float(f.std())
    lost = f <= 0.0
    p_loss = float(lost.mean())
    if sd > 0:
        p_gauss = float(special.ndtr(-mean / sd))
    else:
        p_gauss = float(mean <= 0)
    raw_lost = r <= 0.0
    events = int(np.count_nonzero(raw_lost[1:] & ~raw_lost[:-1]) + (1 if raw_lost[0] else 0))
    return ContactForceIndicators(
        mean_contact_force_N=mean,
        contact_force_sd_N=sd,
        stat_max_N=mean + 3 * sd,
        stat_min_N=mean - 3 * sd,
        actual_max_N=float(f.max()),
        actual_min_N=float(f.min()),
        p_contact_loss=p_loss,
        p_contact_loss_gaussian=p_gauss,
        r_contact=1.0 - p_loss,
        contact_loss_percent=100.0 * float(raw_lost.mean()),
        n_contact_loss_events=events,
        duration_s=float(time[mask][-1] - time[mask][0]),
        lowpass_hz=lowpass_hz,
    )


#: Frequency bands of :func:`band_standard_deviations` used by the reduction reports [Hz]:
#: span passing and its first harmonic, the rest of the pantograph band, dropper passing.
REPORT_BANDS_HZ = ((0.0, 2.0), (2.0, 8.0), (8.0, 20.0))


def band_standard_deviations(time: np.ndarray, force: np.ndarray, bands_hz=REPORT_BANDS_HZ, *,
                             window: tuple[float, float] | None = None) -> list[float]:
    """Standard deviation of a record carried by each frequency band [N] (units of ``force``).

    The windowed record minus its mean is split by its discrete Fourier transform (no taper):
    by Parseval the variance is exactly the sum over frequency bins, so bands that tile
    [0, Nyquist] add up to the total variance; a bin at frequency f belongs to the band with
    f_a <= f < f_b. Use it to see *where* two records' SDs differ (two models can match the
    total SD while their spectra do not).

    Parameters
    ----------
    time : array, shape (n,)
        Uniformly spaced sample times [s].
    force : array, shape (n,)
        The record (any unit).
    bands_hz : sequence of (f_a, f_b)
        Frequency bands [Hz], 0 <= f_a < f_b.
    window : (start, end), optional
        Analysis window in time [s].
    """
    time = np.asarray(time, dtype=float)
    x = np.asarray(force, dtype=float)
    if time.ndim != 1 or x.shape != time.shape or time.size < 2:
        raise ParameterError("force: must be a 1-D record of the same length as time (at least 2 samples)")
    for a, b in bands_hz:
        if not (0.0 <= a < b):
            raise ParameterError(f"bands_hz: band ({a!r}, {b!r}) must satisfy 0 <= f_a < f_b [Hz]")
    if window is not None:
        sel = (time >= window[0]) & (time <= window[1])
        time, x = time[sel], x[sel]
        if x.size < 2:
            raise ParameterError(f"window = {window!r}: holds fewer than 2 samples of the record")
    n = x.size
    spectrum = np.fft.rfft(x - x.mean())
    power = np.abs(spectrum) ** 2 / n**2
    power[1 : (n + 1) // 2] *= 2.0                  # one-sided: every bin but DC and Nyquist twice
    freqs = np.fft.rfftfreq(n, d=(time[-1] - time[0]) / (n - 1))
    return [float(np.sqrt(power[(freqs >= a) & (freqs < b)].sum())) for a, b in bands_hz]
