"""Electrical-thermal assessment of a ROM run (paper Section 3.3, Eq. 14).

Chain: contact-force record F_int(t) -> mean power at the pantograph contact (Holm contact
resistance R(F), Joule I^2 R(F) in contact, arc U_arc |I| during contact loss:
:func:`pantodyn.thermal.mean_contact_power`) ; current -> steady contact-wire temperature from
the IEEE 738 / CIGRE 601 heat balance (linerate: :func:`pantodyn.thermal.assess_thermal_acceleration`)
-> Arrhenius acceleration factor AF -> failure rate AF lambda0 (k0/k)^beta and R(100 s) of
Eq. (12) at the run's stiffness.

Assumption: AF is taken at the *conductor* temperature of the heat balance; the contact spot
is hotter (its power is reported, its temperature is not modelled), so AF is a lower bound of
the local acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Horizon of the reliability reported with the thermal factor: R(100) of paper Table 2 [s].
from pantodyn.studies.table2 import RELIABILITY_HORIZON_S


@dataclass(frozen=True)
class ElectroThermalResult:
    """Contact heating, wire temperature, acceleration factor and its effect on R(100 s).

    Attributes
    ----------
    heating : pantodyn.thermal.ContactHeating
        Mean contact power over the analysis window [W].
    wire : pantodyn.thermal.ThermalAssessment
        Steady conductor temperature [K], heat-balance terms [W/m], Arrhenius AF [-].
    reliability_100s : float
        R(100 s) at the run's k_c with AF = 1 [-].
    reliability_100s_accelerated : float
        R(100 s) with the failure rate multiplied by AF [-].
    """

    heating: object
    wire: object
    reliability_100s: float
    reliability_100s_accelerated: float

    def to_dict(self) -> dict:
        """JSON-ready dict (the ``thermal`` key of ``pantodyn rom --json``): ``contact`` (mean
        powers [W], resistance [ohm], loss fraction), ``wire`` (temperatures [K], heat-balance
        terms [W/m], AF), ``acceleration_factor`` and R(100 s) without / with it."""
        return {
            "current_A": self.wire.current_A,
            "contact": self.heating.to_dict(),
            "wire": self.wire.to_dict(),
            "acceleration_factor": self.wire.acceleration_factor,
            "reliability_100s": self.reliability_100s,
            "reliability_100s_accelerated": self.reliability_100s_accelerated,
        }

    def rows(self) -> list[list[str]]:
        """Table cells for the ``pantodyn rom`` indicator table."""
        h, w = self.heating, self.wire
        return [
            ["current I", f"{w.current_A:g} A"],
            ["mean contact power (Joule + arc, Eq. 14)", f"{h.mean_power_W:.4g} W"],
            ["  of which arc during contact loss", f"{h.mean_arc_power_W:.4g} W"],
            ["  power at the mean force (Jensen ratio)", f"{h.power_at_mean_force_W:.4g} W ({h.jensen_ratio:.4f})"],
            ["contact-wire temperature (linerate)", f"{w.conductor_temperature_K:.2f} K ({w.conductor_temperature_K - 273.15:.1f} degC)"],
            ["Arrhenius acceleration factor AF", f"{w.acceleration_factor:.4g}"],
            [f"R({RELIABILITY_HORIZON_S:g} s), AF = 1 / AF (Eq. 12)",
             f"{self.reliability_100s:.4f} / {self.reliability_100s_accelerated:.4f}"],
        ]


def electrothermal_assessment(time, force, current: float, *, stiffness: float, reference_stiffness: float,
                              analysis_start: float = 0.0, law=None, wire=None, environment=None, arrhenius=None,
                              model: str = "ieee738", failure_rate=None) -> ElectroThermalResult:
    """Run the electrical-thermal chain on a contact-force record (module docstring).

    Parameters
    ----------
    time, force : array
        Sample times [s] and contact force F_int [N] of a ROM run.
    current : float
        Current through the contact and the wire (RMS), >= 0 [A].
    stiffness, reference_stiffness : float
        k_c of the run and the undegraded k0 of the failure-rate law [N/m].
    analysis_start : float
        Start of the window the mean power is taken over [s].
    law, wire, environment, arrhenius : optional
        :class:`~pantodyn.thermal.ContactResistanceLaw`, :class:`~pantodyn.thermal.ContactWire`,
        :class:`~pantodyn.thermal.ThermalEnvironment`, :class:`~pantodyn.thermal.ArrheniusAcceleration`.
    model : {"ieee738", "cigre601"}
        linerate convection model.
    failure_rate : PowerLawFailureRate, optional
        Base rate (default lambda0 = 1e-3 1/s, beta = 1, k0 = ``reference_stiffness``).
    """
    from pantodyn.reliability import PowerLawFailureRate, reliability_function
    from pantodyn.thermal import assess_thermal_acceleration, mean_contact_power

    t = np.asarray(time, dtype=float)
    f = np.asarray(force, dtype=float)[t >= analysis_start]
    heating = mean_contact_power(f, current, law=law)
    assessment = assess_thermal_acceleration(current, wire, environment, arrhenius, model=model)
    rate = failure_rate or PowerLawFailureRate(reference_stiffness=reference_stiffness)
    base = reliability_function(RELIABILITY_HORIZON_S, rate, stiffness).final_reliability
    accelerated = reliability_function(
        RELIABILITY_HORIZON_S, rate.replace(acceleration_factor=rate.acceleration_factor * assessment.acceleration_factor),
        stiffness,
    ).final_reliability
    return ElectroThermalResult(heating=heating, wire=assessment, reliability_100s=base,
                                reliability_100s_accelerated=accelerated)
