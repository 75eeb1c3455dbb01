"""Steady-only vs turbulence-only vs full wind on the ROM (paper Section 3.1, with numbers).

The paper argues that (i) a steady-only wind underestimates the contact-loss probability,
(ii) the contact-force SD and P are governed almost entirely by the turbulent part, and
(iii) a turbulence-only wind misplaces the static deflection and the mean contact force. This
study runs the same ROM scenario four times - no wind, steady only, turbulence only, both -
with the same seed and the same mapping of the wind onto x_c
(:mod:`pantodyn.studies.wind_coupling`: modal acceleration kept), the aerodynamic damping
added to c_c in every wind case, and checks each claim against the numbers.

It reports what the model says, including where it contradicts the paper: with a
stiffness that varies along the span (alpha > 0) the pantograph sees the static wire height
(F_up + Q_mean) / k_c(x), so a steady upward wind load *raises* the periodic part of the
contact-force SD in proportion to Q_mean / F_up; and with a constant-force pantograph
(k_p = 0) no static load can move the mean contact force, which stays F_up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pantodyn.errors import ParameterError

#: Mean lift coefficient of the study's default wind [-]. Assumption: a round wire has
#: C_L = 0 at zero angle of attack, so a horizontal wind would have no steady vertical load at
#: all and the steady-vs-turbulence question would be empty; 0.3 is the illustrative value
#: of the docs/wind.md study recipe (a worn, grooved or iced section carries a mean lift).
STUDY_LIFT_COEFFICIENT = 0.3

#: Relative size below which two mean contact forces are called equal [-]. 0.5 % of F_m:
#: the sampling scatter of the mean over a 95 s record is about 0.02 N here (0.03 %), and
#: EN 50318 accepts the mean contact force of a validated model within a few percent.
MEAN_FORCE_RESOLUTION = 0.005

#: The four cases: name, steady part, turbulent part, aerodynamic damping on c_c.
CASES = (
    ("no wind", False, False, False),
    ("steady only", True, False, True),
    ("turbulence only", False, True, True),
    ("steady + turbulence", True, True, True),
)


def _verdict(holds: bool) -> str:
    return "supported" if holds else "NOT supported"


def _finding(claim: str, verdict: str, evidence: str) -> dict:
    """A checked claim: ``verdict`` is "supported", "NOT supported" or "immaterial" (the
    compared quantities are below what the record resolves); ``supported`` is its boolean."""
    return {"claim": claim, "verdict": verdict, "supported": verdict == "supported", "evidence": evidence}


def study_wind(**overrides):
    """The study's default wind: ``WindParameters()`` with C_L = :data:`STUDY_LIFT_COEFFICIENT`.

    Parameters
    ----------
    **overrides
        Any :class:`~pantodyn.wind.WindParameters` field (SI units as documented there).
    """
    from pantodyn.wind import WindParameters

    return WindParameters(**{"lift_coefficient": STUDY_LIFT_COEFFICIENT, **overrides})


@dataclass(frozen=True)
class WindCase:
    """One ROM run of the study.

    Attributes
    ----------
    name : str
        Case name (:data:`CASES`).
    include_mean, include_turbulence : bool
        Wind parts applied.
    indicators : pantodyn.indicators.ContactForceIndicators
        Contact-force indicators over the analysis window.
    mean_wire_displacement_m, wire_displacement_sd_m : float
        Mean and SD of x_c over the window [m].
    mean_pantograph_displacement_m : float
        Mean of x_p over the window [m].
    wind_force_mean_N, wind_force_sd_N : float
        Mean and SD of the applied Q_w over the window [N].
    """

    name: str
    include_mean: bool
    include_turbulence: bool
    indicators: object
    mean_wire_displacement_m: float
    wire_displacement_sd_m: float
    mean_pantograph_displacement_m: float
    wind_force_mean_N: float
    wind_force_sd_N: float

    def to_dict(self) -> dict:
        """Plain dict (JSON-ready)."""
        return {
            "case": self.name,
            "include_mean": self.include_mean,
            "include_turbulence": self.include_turbulence,
            "mean_wire_displacement_m": self.mean_wire_displacement_m,
            "wire_displacement_sd_m": self.wire_displacement_sd_m,
            "mean_pantograph_displacement_m": self.mean_pantograph_displacement_m,
            "wind_force_mean_N": self.wind_force_mean_N,
            "wind_force_sd_N": self.wind_force_sd_N,
            **self.indicators.to_dict(),
        }


@dataclass
class WindStudyResult:
    """Four-case wind study on one ROM scenario.

    Attributes
    ----------
    cases : list of WindCase
        In the order of :data:`CASES`.
    coupling : RomWindCoupling
        Wind mapping used.
    parameters, scenario : ROMParameters, Scenario
        Inputs (structural c_c, before the aerodynamic damping).
    seed : int
        Seed of the turbulent series (the same in every case).
    turbulence_scale : float
        Amplitude factor on the turbulent part (1 = the physical wind) [-].
    runs : dict
        case name -> ROMResult.
    """

    cases: list
    coupling: object
    parameters: object
    scenario: object
    seed: int
    turbulence_scale: float
    runs: dict = field(default_factory=dict, repr=False)

    def case(self, name: str) -> WindCase:
        """The case called ``name``."""
        return next(c for c in self.cases if c.name == name)

    def findings(self) -> list[dict]:
        """The paper's claims checked against the numbers: ``claim``, ``verdict``, ``supported``,
        ``evidence`` (see :func:`_finding`)."""
        none, steady, turb, both = (self.case(n) for n, *_ in CASES)
        si, ti, bi, ni = steady.indicators, turb.indicators, both.indicators, none.indicators
        out = []
        resolution = 1.0 / self._samples()
        if bi.p_contact_loss > 0 or si.p_contact_loss > 0:
            verdict = _verdict(si.p_contact_loss < bi.p_contact_loss)
            basis = f"time fraction P {si.p_contact_loss:.3g} (steady) vs {bi.p_contact_loss:.3g} (both)"
        else:
            gs, gb = si.p_contact_loss_gaussian, bi.p_contact_loss_gaussian
            verdict = "immaterial" if max(gs, gb) < resolution else _verdict(gs < gb)
            basis = (f"no sample with F_int <= 0 in any case (resolution 1/N = {resolution:.2g}); Gaussian "
                     f"Phi(-F_m/sigma) {gs:.3g} (steady) vs {gb:.3g} (both)"
                     + (f", ratio steady/both {gs / gb:.2g}" if gb > 0 else "")
                     + (", both far below what a record resolves" if verdict == "immaterial" else ""))
        out.append(_finding("a steady-only wind underestimates P(F_int <= 0)", verdict, basis))

        dvar_steady = si.contact_force_sd_N**2 - ni.contact_force_sd_N**2
        dvar_turb = ti.contact_force_sd_N**2 - ni.contact_force_sd_N**2
        alpha = self.scenario.stiffness_variation
        why = ""
        if dvar_steady > 0 and alpha > 0:
            why = (f"; with stiffness_variation = {alpha:g} the pantograph sees the static height (F_up + Q_mean)/k_c(x), "
                   f"so the steady load Q_mean = {steady.wind_force_mean_N:.3g} N scales the periodic response by "
                   f"(F_up + Q_mean)/F_up = {(self.parameters.F_up + steady.wind_force_mean_N) / self.parameters.F_up:.4f}")
        out.append(_finding(
            "the SD (and P) are governed by the turbulent part, the steady part contributes only weakly",
            _verdict(dvar_turb > dvar_steady),
            (f"SD {ni.contact_force_sd_N:.4f} N (no wind), {si.contact_force_sd_N:.4f} (steady), "
                         f"{ti.contact_force_sd_N:.4f} (turbulence), {bi.contact_force_sd_N:.4f} (both); variance added "
                         f"by the steady part {dvar_steady:.4g} N^2, by the turbulence {dvar_turb:.4g} N^2" + why),
        ))

        shift = both.mean_wire_displacement_m - turb.mean_wire_displacement_m
        expected = steady.wind_force_mean_N / self.parameters.k_c
        out.append(_finding(
            "a turbulence-only wind misplaces the static deflection",
            _verdict(expected != 0 and abs(shift) >= 0.5 * abs(expected)),
            (f"mean x_c {1e3 * turb.mean_wire_displacement_m:.4f} mm (turbulence only) vs "
                         f"{1e3 * both.mean_wire_displacement_m:.4f} mm (both): shift {1e3 * shift:.4f} mm, "
                         f"Q_mean/k_c = {1e3 * expected:.4f} mm"),
        ))

        d_mean = bi.mean_contact_force_N - ti.mean_contact_force_N
        k_p = self.parameters.k_p
        out.append(_finding(
            "a turbulence-only wind misplaces the mean contact force",
            _verdict(abs(d_mean) > MEAN_FORCE_RESOLUTION * abs(bi.mean_contact_force_N)),
            (f"mean F_int {ti.mean_contact_force_N:.4f} N (turbulence only) vs {bi.mean_contact_force_N:.4f} N "
                         f"(both), difference {d_mean:+.4f} N; k_p = {k_p:g} N/m: the static balance of Eq. (5) gives "
                         f"F_m = F_up - k_p x_p, so the steady wind moves the mean force by -k_p dx_p "
                         f"= {-k_p * (both.mean_pantograph_displacement_m - turb.mean_pantograph_displacement_m):+.4g} N"),
        ))
        return out

    def _samples(self) -> int:
        run = next(iter(self.runs.values()))
        return int(np.count_nonzero(run.time >= self.scenario.analysis_start))

    def to_dict(self) -> dict:
        """Cases, findings, wind mapping and inputs (JSON-ready)."""
        return {
            "study": "wind: steady only / turbulence only / both on the ROM (paper Section 3.1)",
            "stiffness_variation": self.scenario.stiffness_variation,
            "seed": self.seed,
            "turbulence_scale": self.turbulence_scale,
            "cases": [c.to_dict() for c in self.cases],
            "findings": self.findings(),
            "wind_coupling": self.coupling.to_dict(),
            "parameters": {**self.parameters.model_dump(), **self.scenario.model_dump()},
        }

    def summary(self) -> str:
        """Findings, one line each."""
        return "\n".join(f"[{f['verdict']}] {f['claim']}: {f['evidence']}" for f in self.findings())

    def to_xarray(self):
        """``xarray.Dataset`` with F_int and x_c per case over time, indicators as variables."""
        import xarray as xr

        names = [c.name for c in self.cases]
        time = self.runs[names[0]].time
        data = {
            "contact_force": (("case", "time"), np.stack([self.runs[n].contact_force for n in names]), {"units": "N"}),
            "x_c": (("case", "time"), np.stack([self.runs[n].dataset["x_c"].values for n in names]), {"units": "m"}),
            "wind_force": (("case", "time"), np.stack([self.runs[n].dataset["wind_force"].values for n in names]),
                           {"units": "N", "long_name": "Q_w on x_c"}),
        }
        for key, unit in (("mean_contact_force_N", "N"), ("contact_force_sd_N", "N"), ("p_contact_loss", "1"),
                          ("p_contact_loss_gaussian", "1"), ("stat_min_N", "N")):
            data[key] = ("case", np.array([getattr(c.indicators, key) for c in self.cases]), {"units": unit})
        data["mean_wire_displacement_m"] = ("case", np.array([c.mean_wire_displacement_m for c in self.cases]), {"units": "m"})
        attrs = {f"wind_{k}": v for k, v in self.coupling.to_dict().items()}
        attrs.update({"title": "pantodyn wind study (paper Section 3.1)", "seed": self.seed,
                      "turbulence_scale": self.turbulence_scale, "stiffness_variation": self.scenario.stiffness_variation})
        return xr.Dataset(data, coords={"case": ("case", names), "time": ("time", time, {"units": "s"})}, attrs=attrs)

    def to_netcdf(self, path) -> None:
        """Write :meth:`to_xarray` atomically."""
        from pantodyn.io import write_netcdf

        write_netcdf(self.to_xarray(), path)

    def plot(self, window: float = 10.0):
        """Figure: F_int(t) and x_c(t) of the four cases over ``window`` seconds after the
        analysis start [s]; returns the matplotlib figure."""
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        fig, (a, b) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, constrained_layout=True)
        t0 = self.scenario.analysis_start
        for c in self.cases:
            run = self.runs[c.name]
            keep = (run.time >= t0) & (run.time <= t0 + window)
            a.plot(run.time[keep], run.contact_force[keep], lw=0.8,
                   label=f"{c.name}: SD {c.indicators.contact_force_sd_N:.3g} N")
            b.plot(run.time[keep], 1e3 * run.dataset["x_c"].values[keep], lw=0.8, label=c.name)
        a.set_ylabel("contact force [N]")
        a.legend(fontsize=8, loc="upper right")
        b.set(xlabel="time [s]", ylabel="x_c [mm]")
        a.set_title(f"Wind study, stiffness_variation = {self.scenario.stiffness_variation:g}, "
                    f"turbulence x {self.turbulence_scale:g}", fontsize=10)
        return fig

    def save_plot(self, path) -> None:
        """Write :meth:`plot` to PNG atomically."""
        from pantodyn.io import write_figure

        write_figure(self.plot(), path)


def wind_study(params, scenario, wind=None, *, seed: int | None = None, turbulence_scale: float = 1.0,
               mass_per_length: float | None = None) -> WindStudyResult:
    """Run the four-case wind study (module docstring).

    Parameters
    ----------
    params : ROMParameters
        Structural parameters (structural c_c; the aerodynamic damping is added here).
    scenario : Scenario
        Operating scenario (time grid, stiffness variation, contact law, analysis window).
    wind : WindParameters, optional
        Wind (default :func:`study_wind`: 20 m/s, I = 0.21, C_L = 0.3).
    seed : int, optional
        Seed of the turbulent series (default: the scenario's seed); the same in every case.
    turbulence_scale : float
        Amplitude factor s >= 0 on the turbulent part [-] (1 = physical; the Table 2
        calibration factor reproduces that study's excitation level).
    mass_per_length : float, optional
        Contact-wire mass per length for the mapping [kg/m].

    Returns
    -------
    WindStudyResult
    """
    from pantodyn.rom import simulate
    from pantodyn.studies.wind_coupling import rom_wind_coupling

    if not (math.isfinite(turbulence_scale) and turbulence_scale >= 0):
        raise ParameterError(f"turbulence_scale = {turbulence_scale!r}: out of range; allowed range [0, inf) [-]")
    wind = wind if wind is not None else study_wind()
    seed = scenario.seed if seed is None else seed
    coupling = rom_wind_coupling(params, scenario.span_length, wind, mass_per_length=mass_per_length)
    damped = coupling.with_damping(params)
    cases, runs = [], {}
    for name, mean, turbulence, aero in CASES:
        p = damped if aero else params
        force = coupling.wind_force(seed=seed, include_mean=mean, include_turbulence=turbulence,
                                    turbulence_scale=turbulence_scale) if (mean or turbulence) else None
        run = simulate(p, scenario, wind_force=force)
        runs[name] = run
        keep = run.time >= scenario.analysis_start
        x_c = run.dataset["x_c"].values[keep]
        q = run.dataset["wind_force"].values[keep]
        cases.append(WindCase(
            name=name, include_mean=mean, include_turbulence=turbulence, indicators=run.indicators,
            mean_wire_displacement_m=float(x_c.mean()), wire_displacement_sd_m=float(x_c.std()),
            mean_pantograph_displacement_m=float(run.dataset["x_p"].values[keep].mean()),
            wind_force_mean_N=float(q.mean()), wind_force_sd_N=float(q.std()),
        ))
    return WindStudyResult(cases=cases, coupling=coupling, parameters=params, scenario=scenario, seed=seed,
                           turbulence_scale=float(turbulence_scale), runs=runs)
