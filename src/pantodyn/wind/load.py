"""Wind load on the ROM coordinate and on finite-element nodes; the :class:`WindLoad` result.

Generalised force on the ROM coordinate x_c (paper Eq. 4, Section 3.1):

    Q_w(t) = Q_mean + Q'(t),  Q_mean = p_z int phi dx,  Q'(t) = int q_z'(x, t) phi(x) dx,

with the half-sine span mode of :class:`~pantodyn.wind.parameters.ContactWireMode`. Q'(t)
is generated directly as one Gaussian series with the PSD

    S_Q(f) = A_u^2 S_u(f) J(C_u f / U) + A_w^2 S_w(f) J(C_w f / U)            [N^2/Hz]

(A_u, A_w: buffeting gains; J: joint acceptance of the mode for the Davenport coherence,
:func:`~pantodyn.wind.aerodynamics.half_sine_joint_acceptance`), which is exact for the
linear quasi-steady load and much cheaper than integrating a generated field; the tests check
it against the integral of the field from :func:`nodal_wind_forces`.

Random streams: ``seed`` (int or None) is split with ``numpy.random.SeedSequence(seed).spawn(3)``
into independent streams for u at the nodes, w at the nodes, and Q'(t), so the ROM series and
the FE field are each reproducible and do not depend on each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pantodyn.errors import ParameterError
from pantodyn.wind import aerodynamics as aero
from pantodyn.wind.generation import coherent_gaussian_series, gaussian_series, rfft_frequencies
from pantodyn.wind.parameters import ContactWireMode, WindParameters
from pantodyn.wind.spectra import along_wind_psd, integrate_psd, vertical_wind_psd

#: Log-spaced grid on which the target variances are integrated (with power-law tails,
#: :func:`~pantodyn.wind.spectra.integrate_psd`) [Hz].
VARIANCE_GRID_HZ = np.logspace(-6, 3, 2701)


def _streams(seed) -> list[np.random.SeedSequence]:
    if seed is not None and not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise ParameterError(f"seed = {seed!r}: must be a non-negative integer or None")
    return np.random.SeedSequence(seed).spawn(3)


def _uniform_time(time) -> tuple[np.ndarray, float]:
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size < 4 or not np.all(np.isfinite(t)):
        raise ParameterError("time: must be a 1-D array of at least 4 finite samples [s]")
    steps = np.diff(t)
    if np.any(steps <= 0) or np.ptp(steps) > 1e-6 * steps.mean():
        raise ParameterError("time: must be strictly increasing and uniformly spaced [s]")
    return t, float(steps.mean())


def generalised_buffeting_psd(wind: WindParameters, mode: ContactWireMode):
    """PSD S_Q(f) of the turbulent generalised force on x_c (module docstring) [N^2/Hz].

    Parameters
    ----------
    wind : WindParameters
        Wind and wire description.
    mode : ContactWireMode
        Span length and measurement position of the mode.

    Returns
    -------
    callable
        f [Hz] -> S_Q(f) [N^2/Hz].
    """
    a_u, a_w = aero.buffeting_coefficients(wind)
    s_u, s_w = along_wind_psd(wind), vertical_wind_psd(wind)
    u_speed = wind.mean_wind_speed
    length, xi0 = mode.span_length, mode.measurement_position

    def psd(f):
        f = np.asarray(f, dtype=float)
        if u_speed == 0:
            return np.zeros_like(f)
        out = np.zeros_like(f)
        if a_u != 0:
            out += a_u**2 * s_u(f) * aero.half_sine_joint_acceptance(wind.coherence_decay_along * np.abs(f) / u_speed, length, xi0)
        if a_w != 0:
            out += a_w**2 * s_w(f) * aero.half_sine_joint_acceptance(wind.coherence_decay_vertical * np.abs(f) / u_speed, length, xi0)
        return out

    return psd


def _net_damping(wind: WindParameters, mode: ContactWireMode) -> float:
    return mode.modal_damping + aero.modal_aerodynamic_damping(wind, mode)


def generalised_wind_force(
    time,
    wind: WindParameters | None = None,
    mode: ContactWireMode | None = None,
    *,
    seed: int | None = 0,
    include_mean: bool = True,
    include_turbulence: bool = True,
    net_damping_filter: bool = False,
) -> np.ndarray:
    """Q_w(t) on the ROM coordinate x_c, sampled on the ROM's time grid [N] (upward positive).

    Pass the result as the ROM's ``wind_force`` array. Steady-only: ``include_turbulence=False``;
    turbulence-only: ``include_mean=False``.

    Parameters
    ----------
    time : array, shape (N,)
        Uniform time grid [s] (N >= 4).
    wind : WindParameters, optional
        Wind description (defaults: ``WindParameters()``).
    mode : ContactWireMode, optional
        Mode description (defaults: ``ContactWireMode()``).
    seed : int or None
        Seed of the turbulent part (module docstring).
    include_mean, include_turbulence : bool
        Which parts of Q_w to include.
    net_damping_filter : bool
        Filter the turbulent part with :func:`~pantodyn.wind.aerodynamics.admittance_ratio`
        so that a ROM run with the structural c_c alone responds as with c_c + c_aero. Use
        either this filter or add :func:`~pantodyn.wind.aerodynamics.modal_aerodynamic_damping`
        to c_c, never both.
    """
    wind = wind or WindParameters()
    mode = mode or ContactWireMode()
    t, dt = _uniform_time(time)
    streams = _streams(seed)
    out = np.zeros(t.size)
    if include_mean:
        p_z, _ = aero.mean_wind_load(wind)
        out += float(aero.uniform_load_generalised_force(p_z, mode.span_length, mode.measurement_position))
    if include_turbulence:
        q = gaussian_series(generalised_buffeting_psd(wind, mode), t.size, dt, seed=streams[2])
        if net_damping_filter:
            q = aero.apply_admittance_ratio(
                q, dt, mode.modal_mass, mode.modal_stiffness, mode.modal_damping, _net_damping(wind, mode)
            )
        out += q
    return out


def tributary_lengths(node_positions) -> np.ndarray:
    """Length of wire each node carries: half the distance to each neighbour [m].

    Parameters
    ----------
    node_positions : array, shape (n,)
        Node positions along the wire, any order, n >= 2 [m].
    """
    x = np.asarray(node_positions, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ParameterError("node_positions: need at least 2 nodes [m]")
    order = np.argsort(x, kind="stable")
    xs = x[order]
    half = 0.5 * np.diff(xs)
    lengths_sorted = np.concatenate([half, [0.0]]) + np.concatenate([[0.0], half])
    out = np.empty_like(x)
    out[order] = lengths_sorted
    return out


def nodal_wind_forces(
    node_positions,
    n_samples: int,
    time_step: float,
    wind: WindParameters | None = None,
    *,
    lengths=None,
    seed: int | None = 0,
    include_mean: bool = True,
    include_turbulence: bool = True,
) -> np.ndarray:
    """Vertical wind forces on finite-element nodes of the contact wire [N], shape (n, N).

    F_i(t) = (p_z + A_u u(x_i, t) + A_w w(x_i, t)) l_i, with u and w generated at the nodes
    with their spectra and Davenport coherence along the wire
    (:func:`~pantodyn.wind.generation.coherent_gaussian_series`; cost O(n N log N)).

    Parameters
    ----------
    node_positions : array, shape (n,)
        Node positions along the wire [m].
    n_samples : int
        Number of time samples N [-].
    time_step : float
        dt [s].
    wind : WindParameters, optional
        Wind description (defaults: ``WindParameters()``).
    lengths : array, shape (n,), optional
        Tributary length of each node [m] (default: :func:`tributary_lengths`).
    seed : int or None
        Seed (module docstring).
    include_mean, include_turbulence : bool
        Which parts to include.
    """
    wind = wind or WindParameters()
    x = np.asarray(node_positions, dtype=float)
    ell = tributary_lengths(x) if lengths is None else np.asarray(lengths, dtype=float)
    if ell.shape != x.shape:
        raise ParameterError("lengths: must have one value per node [m]")
    streams = _streams(seed)
    load = np.zeros((x.size, n_samples))
    if include_mean:
        load += aero.mean_wind_load(wind)[0]
    if include_turbulence and wind.mean_wind_speed > 0:
        a_u, a_w = aero.buffeting_coefficients(wind)
        common = dict(mean_wind_speed=wind.mean_wind_speed)
        if a_u != 0:
            load += a_u * coherent_gaussian_series(
                along_wind_psd(wind), x, n_samples, time_step,
                coherence_decay=wind.coherence_decay_along, seed=streams[0], **common,
            )
        if a_w != 0:
            load += a_w * coherent_gaussian_series(
                vertical_wind_psd(wind), x, n_samples, time_step,
                coherence_decay=wind.coherence_decay_vertical, seed=streams[1], **common,
            )
    return load * ell[:, None]


def wire_response_sd(wind: WindParameters, mode: ContactWireMode) -> float:
    """SD of x_c of the wire mode alone (no pantograph) under Q'(t), with net damping [m]:
    sigma_x^2 = int S_Q |H_net|^2 df, H_net = 1 / (k_c - m_c w^2 + i w (c_c + c_aero)).
    NaN when the net damping is <= 0 (galloping).

    Parameters
    ----------
    wind : WindParameters
        Wind description.
    mode : ContactWireMode
        Mode description.
    """
    c_net = _net_damping(wind, mode)
    if c_net <= 0:
        return math.nan
    fn = mode.natural_frequency
    zeta = c_net / (2 * math.sqrt(mode.modal_stiffness * mode.modal_mass))
    band = fn * (1 + zeta * np.linspace(-30, 30, 1201))
    f = np.unique(np.concatenate([VARIANCE_GRID_HZ, band[band > 0]]))
    w = 2 * np.pi * f
    h2 = 1.0 / ((mode.modal_stiffness - mode.modal_mass * w**2) ** 2 + (w * c_net) ** 2)
    return math.sqrt(max(integrate_psd(f, generalised_buffeting_psd(wind, mode)(f) * h2), 0.0))


@dataclass(frozen=True)
class WindLoad:
    """Wind load on the contact wire and on the ROM coordinate x_c (paper Eq. 4, Section 3.1).

    Attributes
    ----------
    wind, mode : WindParameters, ContactWireMode
        Inputs.
    seed : int or None
        Seed of the turbulent series.
    mean_vertical_load, mean_horizontal_load : float
        Mean quasi-steady load per metre, upward / downwind positive [N/m].
    mean_generalised_force : float
        Q_mean on x_c [N].
    static_deflection : float
        Q_mean / k_c, shift of the x_c equilibrium [m].
    blowoff : float
        Mid-span horizontal blow-off p_y L^2 / (8 T) [m].
    generalised_force_sd : float
        Target SD of Q'(t), integral of S_Q over (0, inf) [N].
    generalised_force_sd_band : float
        Target SD of Q'(t) represented on the FFT grid [1 / (2 N dt), 1 / (2 dt)] [N].
    den_hartog_parameter : float
        dC_L/dalpha + C_D [-].
    aerodynamic_damping : float
        c_aero per metre [N s/m^2].
    modal_aerodynamic_damping : float
        c_aero on x_c [N s/m] (add to c_c).
    net_modal_damping : float
        c_c + modal c_aero [N s/m].
    vortex_shedding_frequency : float
        St U / d [Hz].
    lock_in_wind_speed : float
        Wind speed at which vortex shedding meets f_n [m/s].
    reynolds_number : float
        U d / nu [-].
    wire_response_sd : float
        SD of x_c for the wire mode alone under Q'(t) with net damping [m] (NaN if unstable).
    time : ndarray
        Time grid [s].
    turbulent_generalised_force : ndarray
        Q'(t) [N] (without the admittance filter).
    """

    wind: WindParameters
    mode: ContactWireMode
    seed: int | None
    mean_vertical_load: float
    mean_horizontal_load: float
    mean_generalised_force: float
    static_deflection: float
    blowoff: float
    generalised_force_sd: float
    generalised_force_sd_band: float
    den_hartog_parameter: float
    aerodynamic_damping: float
    modal_aerodynamic_damping: float
    net_modal_damping: float
    vortex_shedding_frequency: float
    lock_in_wind_speed: float
    reynolds_number: float
    wire_response_sd: float
    time: np.ndarray = field(repr=False)
    turbulent_generalised_force: np.ndarray = field(repr=False)

    @property
    def galloping_prone(self) -> bool:
        """Den Hartog's criterion dC_L/dalpha + C_D < 0 [-]."""
        return self.den_hartog_parameter < 0

    @property
    def stable(self) -> bool:
        """Net modal damping c_c + c_aero > 0 (no galloping instability of x_c) [-]."""
        return self.net_modal_damping > 0

    @property
    def time_step(self) -> float:
        """Sampling interval [s]."""
        return float(self.time[1] - self.time[0])

    @property
    def generalised_force(self) -> np.ndarray:
        """Q_w(t) = Q_mean + Q'(t) [N]."""
        return self.mean_generalised_force + self.turbulent_generalised_force

    def generalised_force_psd(self, frequency) -> np.ndarray:
        """Target S_Q at ``frequency`` [Hz] -> [N^2/Hz]."""
        return generalised_buffeting_psd(self.wind, self.mode)(frequency)

    def wind_force(self, include_mean: bool = True, include_turbulence: bool = True):
        """Callable t [s] -> Q_w(t) [N] for the ROM: linear interpolation of the sampled series,
        periodic with the record length (the FFT series is periodic).

        Parameters
        ----------
        include_mean, include_turbulence : bool
            Which parts to include.
        """
        t0, dt = float(self.time[0]), self.time_step
        values = np.zeros(self.time.size)
        if include_mean:
            values = values + self.mean_generalised_force
        if include_turbulence:
            values = values + self.turbulent_generalised_force
        wrapped = np.append(values, values[0])
        grid = np.arange(wrapped.size) * dt
        period = self.time.size * dt

        def force(t):
            tau = np.mod(np.asarray(t, dtype=float) - t0, period)
            result = np.interp(tau, grid, wrapped)
            return float(result) if result.ndim == 0 else result

        return force

    def to_dict(self) -> dict:
        """Scalar results with unit-suffixed keys (what ``pantodyn wind --json`` prints)."""
        fn = self.mode.natural_frequency
        c_c = self.mode.modal_damping
        critical = 2 * math.sqrt(self.mode.modal_stiffness * self.mode.modal_mass)
        peak = (c_c / self.net_modal_damping) if self.stable else math.inf
        return {
            "mean_wind_speed_m_s": self.wind.mean_wind_speed,
            "turbulence_intensity": self.wind.turbulence_intensity,
            "spectrum": self.wind.spectrum,
            "vertical_spectrum": self.wind.vertical_spectrum,
            "component": self.wind.component,
            "mean_vertical_load_N_m": self.mean_vertical_load,
            "mean_horizontal_load_N_m": self.mean_horizontal_load,
            "mean_generalised_force_N": self.mean_generalised_force,
            "static_deflection_m": self.static_deflection,
            "blowoff_m": self.blowoff,
            "generalised_force_sd_N": self.generalised_force_sd,
            "generalised_force_sd_band_N": self.generalised_force_sd_band,
            "generalised_force_sd_sample_N": float(np.std(self.turbulent_generalised_force)),
            "den_hartog_parameter": self.den_hartog_parameter,
            "galloping_prone": self.galloping_prone,
            "aerodynamic_damping_N_s_m2": self.aerodynamic_damping,
            "modal_aerodynamic_damping_N_s_m": self.modal_aerodynamic_damping,
            "structural_modal_damping_N_s_m": c_c,
            "net_modal_damping_N_s_m": self.net_modal_damping,
            "net_damping_ratio": self.net_modal_damping / critical,
            "stable": self.stable,
            "admittance_peak_factor": peak,
            "natural_frequency_Hz": fn,
            "vortex_shedding_frequency_Hz": self.vortex_shedding_frequency,
            "lock_in_wind_speed_m_s": self.lock_in_wind_speed,
            "reynolds_number": self.reynolds_number,
            "wire_response_sd_m": self.wire_response_sd,
            "duration_s": self.time.size * self.time_step,
            "time_step_s": self.time_step,
            "seed": self.seed,
        }

    def summary(self) -> str:
        """Human-readable multi-line summary [SI units named on each line]."""
        d = self.to_dict()
        verdict = "galloping-prone (dC_L/dalpha + C_D < 0)" if d["galloping_prone"] else "not galloping-prone"
        lines = [
            f"wind {d['mean_wind_speed_m_s']:g} m/s, I = {d['turbulence_intensity']:g}, spectra "
            f"{d['spectrum']} (u) / {d['vertical_spectrum']} (w), components: {d['component']}",
            f"mean load per metre: vertical {d['mean_vertical_load_N_m']:.4g} N/m, horizontal "
            f"{d['mean_horizontal_load_N_m']:.4g} N/m; blow-off {d['blowoff_m']:.4g} m",
            f"generalised mean force on x_c: {d['mean_generalised_force_N']:.4g} N "
            f"(static shift {d['static_deflection_m']:.4g} m)",
            f"SD of the turbulent generalised force: {d['generalised_force_sd_N']:.4g} N target, "
            f"{d['generalised_force_sd_sample_N']:.4g} N in the generated series",
            f"Den Hartog dC_L/dalpha + C_D = {d['den_hartog_parameter']:.4g}: {verdict}",
            f"aerodynamic damping {d['aerodynamic_damping_N_s_m2']:.4g} N s/m^2, on x_c "
            f"{d['modal_aerodynamic_damping_N_s_m']:.4g} N s/m; net c_c + c_aero = "
            f"{d['net_modal_damping_N_s_m']:.4g} N s/m (zeta {d['net_damping_ratio']:.4g})"
            + ("" if d["stable"] else " <= 0: UNSTABLE (galloping), linear model not valid"),
            f"vortex shedding {d['vortex_shedding_frequency_Hz']:.4g} Hz (Re {d['reynolds_number']:.3g}); "
            f"lock-in with f_n = {d['natural_frequency_Hz']:.4g} Hz at U = {d['lock_in_wind_speed_m_s']:.3g} m/s",
        ]
        return "\n".join(lines)

    def welch_psd(self, segment_duration: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Welch estimate of the PSD of Q'(t) (Hann, no overlap), ([Hz], [N^2/Hz]).

        Parameters
        ----------
        segment_duration : float, optional
            Segment length [s]; default min(60 s, record / 8), at least 16 samples.
        """
        from scipy import signal

        record = self.time.size * self.time_step
        seg = min(60.0, record / 8) if segment_duration is None else segment_duration
        nper = int(min(self.time.size, max(16, round(seg / self.time_step))))
        return signal.welch(self.turbulent_generalised_force, fs=1.0 / self.time_step, window="hann", nperseg=nper, noverlap=0)

    def to_xarray(self):
        """xarray.Dataset: Q_w(t), Q'(t), target and Welch PSDs, scalars as attributes."""
        import xarray as xr

        f_grid = rfft_frequencies(self.time.size, self.time_step)[1:]
        f_w, p_w = self.welch_psd()
        attrs = {k: (int(v) if isinstance(v, bool) else ("none" if v is None else v)) for k, v in self.to_dict().items()}
        attrs["title"] = "pantodyn wind load on the ROM coordinate x_c (paper Eq. 4, Section 3.1)"
        ds = xr.Dataset(
            {
                "generalised_force": ("time", self.generalised_force, {"units": "N", "long_name": "Q_w(t) on x_c"}),
                "turbulent_generalised_force": ("time", self.turbulent_generalised_force, {"units": "N"}),
                "target_psd": ("frequency", self.generalised_force_psd(f_grid), {"units": "N^2/Hz"}),
                "welch_psd": ("welch_frequency", p_w, {"units": "N^2/Hz"}),
            },
            coords={
                "time": ("time", self.time, {"units": "s"}),
                "frequency": ("frequency", f_grid, {"units": "Hz"}),
                "welch_frequency": ("welch_frequency", f_w, {"units": "Hz"}),
            },
            attrs=attrs,
        )
        return ds

    def to_netcdf(self, path):
        """Write :meth:`to_xarray` atomically (:func:`pantodyn.io.write_netcdf`)."""
        from pantodyn.io import write_netcdf

        return write_netcdf(self.to_xarray(), path)

    def plot(self, max_time: float = 120.0):
        """Figure: Q_w(t) over the first ``max_time`` seconds [s], and target vs Welch PSD of Q'."""
        import matplotlib.pyplot as plt

        fig, (ax_t, ax_f) = plt.subplots(2, 1, figsize=(8, 7))
        keep = self.time <= self.time[0] + max_time
        ax_t.plot(self.time[keep], self.generalised_force[keep], lw=0.7)
        ax_t.axhline(self.mean_generalised_force, color="k", lw=0.8, ls="--", label="mean")
        ax_t.set(xlabel="time [s]", ylabel="Q_w [N]", title="Generalised wind force on x_c")
        ax_t.legend(loc="upper right")
        f_w, p_w = self.welch_psd()
        f_w, p_w = f_w[1:], p_w[1:]
        ax_f.loglog(f_w, p_w, lw=0.8, label="generated (Welch)")
        ax_f.loglog(f_w, self.generalised_force_psd(f_w), "k", lw=1.2, label="target S_Q")
        ax_f.axvline(self.mode.natural_frequency, color="r", lw=0.8, ls=":", label="f_n")
        ax_f.set(xlabel="frequency [Hz]", ylabel="S_Q [N^2/Hz]")
        ax_f.legend(loc="lower left")
        fig.tight_layout()
        return fig


def wind_load(
    wind: WindParameters | None = None,
    mode: ContactWireMode | None = None,
    *,
    duration: float = 600.0,
    time_step: float = 0.01,
    seed: int | None = 0,
) -> WindLoad:
    """Compute the wind load on the ROM coordinate: mean, turbulent series, damping, checks.

    Parameters
    ----------
    wind : WindParameters, optional
        Wind and wire (default ``WindParameters()``).
    mode : ContactWireMode, optional
        Dominant mode (default ``ContactWireMode()``).
    duration : float
        Length of the turbulent series [s] (> 0, at least 4 samples).
    time_step : float
        Sampling interval [s] (> 0).
    seed : int or None
        Seed of the turbulent series.
    """
    wind = wind or WindParameters()
    mode = mode or ContactWireMode()
    if not (math.isfinite(time_step) and time_step > 0):
        raise ParameterError(f"time_step = {time_step!r}: out of range; allowed range (0, inf) [s]")
    if not (math.isfinite(duration) and duration >= 4 * time_step):
        raise ParameterError(
            f"duration = {duration!r}: out of range; allowed range [{4 * time_step:g}, inf) [s] (>= 4 time steps)"
        )
    n = int(round(duration / time_step))
    time = np.arange(n) * time_step
    p_z, p_y = aero.mean_wind_load(wind)
    q_mean = float(aero.uniform_load_generalised_force(p_z, mode.span_length, mode.measurement_position))
    psd = generalised_buffeting_psd(wind, mode)
    f_grid = rfft_frequencies(n, time_step)
    df = 1.0 / (n * time_step)
    band_var = float(np.sum(psd(f_grid[1 : (n + 1) // 2])) * df)
    series = generalised_wind_force(time, wind, mode, seed=seed, include_mean=False)
    return WindLoad(
        wind=wind,
        mode=mode,
        seed=seed,
        mean_vertical_load=p_z,
        mean_horizontal_load=p_y,
        mean_generalised_force=q_mean,
        static_deflection=q_mean / mode.modal_stiffness,
        blowoff=float(aero.midspan_blowoff(p_y, mode.span_length, mode.tension)),
        generalised_force_sd=math.sqrt(max(integrate_psd(VARIANCE_GRID_HZ, psd(VARIANCE_GRID_HZ)), 0.0)),
        generalised_force_sd_band=math.sqrt(band_var),
        den_hartog_parameter=aero.den_hartog_parameter(wind),
        aerodynamic_damping=aero.aerodynamic_damping_per_length(wind),
        modal_aerodynamic_damping=aero.modal_aerodynamic_damping(wind, mode),
        net_modal_damping=_net_damping(wind, mode),
        vortex_shedding_frequency=float(aero.vortex_shedding_frequency(wind.mean_wind_speed, wind.wire_diameter, wind.strouhal_number)),
        lock_in_wind_speed=aero.lock_in_wind_speed(mode.natural_frequency, wind.wire_diameter, wind.strouhal_number),
        reynolds_number=float(aero.reynolds_number(wind.mean_wind_speed, wind.wire_diameter)),
        wire_response_sd=wire_response_sd(wind, mode),
        time=time,
        turbulent_generalised_force=series,
    )
