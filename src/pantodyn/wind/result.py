"""The :class:`WindLoad` result and its orchestrator :func:`wind_load` (paper Section 3.1).

:func:`wind_load` evaluates everything the wind module knows about one wind on one mode: mean
load and blow-off, the turbulent generalised force Q'(t) on the ROM coordinate and its
target PSD, the aerodynamic damping and Den Hartog verdict, vortex shedding, and the
response of the wire mode alone. The formulas are in :mod:`pantodyn.wind.forcing` and
:mod:`pantodyn.wind.aerodynamics`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pantodyn.errors import ParameterError
from pantodyn.wind import aerodynamics as aero
from pantodyn.wind.forcing import (
    VARIANCE_GRID_HZ,
    generalised_buffeting_psd,
    generalised_wind_force,
    net_modal_damping,
    wire_response_sd,
)
from pantodyn.wind.generation import rfft_frequencies
from pantodyn.wind.parameters import ContactWireMode, WindParameters
from pantodyn.wind.spectra import integrate_psd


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
        """Write :meth:`to_xarray` atomically to ``path`` (:func:`pantodyn.io.write_netcdf`)."""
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
        net_modal_damping=net_modal_damping(wind, mode),
        vortex_shedding_frequency=float(aero.vortex_shedding_frequency(wind.mean_wind_speed, wind.wire_diameter, wind.strouhal_number)),
        lock_in_wind_speed=aero.lock_in_wind_speed(mode.natural_frequency, wind.wire_diameter, wind.strouhal_number),
        reynolds_number=float(aero.reynolds_number(wind.mean_wind_speed, wind.wire_diameter)),
        wire_response_sd=wire_response_sd(wind, mode),
        time=time,
        turbulent_generalised_force=series,
    )
