"""Electrical-thermal effects as degradation accelerators (framework paper Section 3.3, Eq. 14).

The paper does not treat the thermal problem as a design problem of its own: Joule heating
``P = I^2 R`` (Eq. 14) at an unstable, force-dependent contact and in the contact wire
raises temperatures, and temperature accelerates degradation and failures. This module
provides the pieces of that chain:

1. **Contact spot** - :func:`contact_resistance` (Holm's constriction law, ``R = R0 (F0/F)^n``),
   :func:`contact_power` (Joule power in contact, arc power ``U_arc |I|`` during contact loss)
   and :func:`mean_contact_power` over a contact-force record: because ``R(F)`` is convex,
   force fluctuation alone raises the mean power above the power at the mean force (Jensen's
   inequality), and contact loss adds arcing.
2. **Contact wire** - steady conductor temperature from the heat balance
   ``P_J + P_s = P_c + P_r`` (Joule, solar, convective, radiative; IEEE Std 738-2012 or
   CIGRE TB 601) solved by the ``linerate`` package for a CTMH-120-like wire:
   :func:`conductor_temperature`, :func:`heat_balance_terms`, :func:`steady_state_ampacity`.
3. **Acceleration** - :func:`arrhenius_acceleration_factor`
   ``AF = exp(Ea / k_B (1/T_ref - 1/T))``, used to speed up a degradation history
   (:mod:`pantodyn.degradation`, ``k(t) = h(AF t)``) and to scale a failure rate
   (:mod:`pantodyn.reliability`). :func:`assess_thermal_acceleration` runs 2 -> 3.

Temperatures are in kelvin everywhere in this module; they are converted to degrees Celsius
(``T - 273.15``) only at the boundary with ``linerate``, which works in Celsius.

References
----------
- R. Holm, *Electric Contacts: Theory and Application*, 4th ed., Springer, 1967 (constriction
  resistance, elastic and plastic contact spots, minimum arc voltage).
- IEEE Std 738-2012, *Calculating the Current-Temperature Relationship of Bare Overhead
  Conductors*.
- CIGRE Technical Brochure 601 (2014), *Guide for thermal rating calculations of overhead lines*.
- ``linerate`` (Statnett), https://github.com/statnett/linerate (IEEE 738 / CIGRE 601 models).
- TB/T 2809-2017 as quoted in ``/work/shared/reference/standards.md`` (CTMH-120 data).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from pantodyn.errors import ParameterError, did_you_mean
from pantodyn.parameters import ParameterSet, quantity

#: Offset between kelvin and degrees Celsius [K].
ZERO_CELSIUS_K = 273.15

#: Boltzmann constant in electronvolt per kelvin, k_B / e (CODATA 2018, exact) [eV/K].
BOLTZMANN_EV_PER_K = 8.617333262e-5

#: Default activation energy of the Arrhenius acceleration [eV]. Assumption: the paper gives
#: none; 0.7 eV is the generic default of reliability-engineering practice when the
#: mechanism is unknown (e.g. JEDEC JEP122 guidance). Thermal softening (recovery /
#: recrystallisation) of copper alloys has higher activation energies, about 1-2 eV
#: (recollection); set the value for the mechanism you model.
DEFAULT_ACTIVATION_ENERGY_EV = 0.7

#: Default reference temperature of the Arrhenius factor [K]: 20 degC, the temperature of the
#: conductor data. Assumption: the base degradation and failure rates are understood at T_ref.
DEFAULT_REFERENCE_TEMPERATURE_K = 293.15

#: Resistance temperature coefficient of annealed copper at 20 degC (IEC 60028) [1/K] and the
#: resistivity it refers to [ohm m]; used to derive the coefficient of CuMg (below).
_COPPER_ALPHA_20 = 0.00393
_COPPER_RESISTIVITY_20 = 1.0 / 58.0e6

#: CTMH-120 resistance at 20 degC (TB/T 2809-2017 as quoted in standards.md) [ohm/m].
CTMH120_RESISTANCE_20C = 0.2113e-3
#: Nominal cross-section of a 120 mm^2 contact wire [m^2].
CTMH120_AREA = 120.0e-6
#: Temperature coefficient of CTMH-120 [1/K], derived (assumption) from Matthiessen's rule:
#: the alloy adds a temperature-independent residual resistivity to copper's, so d(rho)/dT is
#: copper's, 0.00393 * 1.724e-8 ohm m/K, divided by rho_20 = R20 * A = 2.536e-8 ohm m.
CTMH120_TEMPERATURE_COEFFICIENT = _COPPER_ALPHA_20 * _COPPER_RESISTIVITY_20 / (CTMH120_RESISTANCE_20C * CTMH120_AREA)


def _array(value, name: str, unit: str, *, ge=None, gt=None) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name}: must be finite everywhere; allowed range any finite value [{unit}]")
    if gt is not None and np.any(arr <= gt):
        raise ParameterError(
            f"{name} = {float(arr[arr <= gt].flat[0])!r}: out of range; allowed range ({gt:g}, inf) [{unit}]"
        )
    if ge is not None and np.any(arr < ge):
        raise ParameterError(
            f"{name} = {float(arr[arr < ge].flat[0])!r}: out of range; allowed range [{ge:g}, inf) [{unit}]"
        )
    return arr


def _scalar_or_array(arr: np.ndarray):
    return float(arr) if np.ndim(arr) == 0 else arr


# --------------------------------------------------------------------------------------------
# Eq. (14) and the force-dependent contact
# --------------------------------------------------------------------------------------------


def joule_heating(current, resistance):
    """Joule heating ``P = I^2 R`` (paper Eq. 14).

    Parameters
    ----------
    current : float or array
        Current magnitude (RMS for AC) [A].
    resistance : float or array
        Resistance of the element, >= 0; may be ``inf`` (open contact) [ohm]
        (or [ohm/m] for a conductor, giving [W/m]).

    Returns
    -------
    float or array
        Dissipated power [W] (or [W/m]); ``inf`` where the resistance is infinite and I != 0.
    """
    i = _array(current, "current", "A")
    r = np.asarray(resistance, dtype=float)
    if np.any(np.isnan(r)) or np.any(r < 0):
        raise ParameterError("resistance: must be >= 0 (inf allowed); allowed range [0, inf] [ohm]")
    with np.errstate(invalid="ignore"):
        p = np.where(i == 0, 0.0, i**2 * r)
    return _scalar_or_array(p)


class ContactResistanceLaw(ParameterSet):
    """Holm-type force-dependent contact resistance of the contact-wire / carbon-strip contact.

    ``R(F) = R0 (F0 / F)^n`` for ``F > 0``. With Holm's constriction resistance
    ``R = rho / (2 a)`` of a contact spot of radius ``a``: a plastically deformed spot has
    ``a = sqrt(F / (pi H))`` (H the hardness), so ``n = 1/2``; an elastic (Hertzian) spot has
    ``a ~ F^(1/3)``, so ``n = 1/3`` (Holm 1967). Real contacts lie in between.

    During contact loss (``F <= 0``) the resistance is infinite (open circuit); the current
    then flows through an arc whose power is ``U_arc |I|`` (:func:`contact_power`).

    Defaults (assumptions; the paper gives no values):

    - ``reference_force`` F0 = 70 N, the paper's mean contact force (Table 2);
    - ``reference_resistance`` R0 = 0.01 ohm at F0, an order-of-magnitude assumption:
      Holm's single-spot estimate ``(rho_strip + rho_wire) / (4 a)`` with a plastic spot
      ``a = sqrt(F0/(pi H))``, carbon resistivity ~3.5e-5 ohm m and hardness ~0.3 GPa gives
      ~0.03 ohm, an upper bound since a strip touches the wire through several spots in
      parallel and metal-impregnated strips conduct better; laboratory carbon-strip / copper
      contacts are reported at about 10 mohm and above depending on force, current and
      surface state (recollection). Calibrate against measurements for real use;
    - ``exponent`` n = 1/2 (plastic spots);
    - ``arc_voltage`` U_arc = 25 V: the voltage of a short pantograph arc is dominated by the
      electrode falls, about 20-30 V for copper/carbon (Holm's minimum arc voltage ~13 V for
      copper and ~20 V for carbon electrodes, recollection); the arc-column drop of longer
      arcs is neglected.
    """

    reference_resistance: float = quantity(
        0.01, unit="ohm", gt=0, description="Contact resistance R0 at the reference force (assumption)"
    )
    reference_force: float = quantity(70.0, unit="N", gt=0, description="Reference contact force F0 (paper Table 2)")
    exponent: float = quantity(0.5, unit="-", gt=0, le=1, description="Holm exponent n: 1/2 plastic, 1/3 elastic")
    arc_voltage: float = quantity(25.0, unit="V", ge=0, description="Arc voltage U_arc during contact loss (assumption)")

    def resistance(self, force):
        """Contact resistance [ohm] at contact force ``force`` [N]; ``inf`` for F <= 0."""
        return contact_resistance(
            force,
            reference_resistance=self.reference_resistance,
            reference_force=self.reference_force,
            exponent=self.exponent,
        )

    def power(self, force, current):
        """Power dissipated at the contact [W]: I^2 R(F) in contact, U_arc |I| in contact loss."""
        return contact_power(force, current, law=self)


def contact_resistance(force, *, reference_resistance: float = 0.01, reference_force: float = 70.0, exponent: float = 0.5):
    """Holm force-dependent contact resistance ``R = R0 (F0/F)^n`` (see :class:`ContactResistanceLaw`).

    Parameters
    ----------
    force : float or array
        Contact force F, positive in compression [N].
    reference_resistance : float
        R0, resistance at the reference force, > 0 [ohm].
    reference_force : float
        F0, > 0 [N].
    exponent : float
        n in (0, 1]: 1/2 for plastic contact spots, 1/3 for elastic ones (Holm) [-].

    Returns
    -------
    float or array
        Contact resistance [ohm]; ``inf`` where ``F <= 0`` (contact loss: open circuit).
        Strictly decreasing in F for F > 0.
    """
    law = ContactResistanceLaw(
        reference_resistance=reference_resistance, reference_force=reference_force, exponent=exponent
    )
    f = _array(force, "force", "N")
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(f > 0, law.reference_resistance * (law.reference_force / np.where(f > 0, f, 1.0)) ** law.exponent, np.inf)
    return _scalar_or_array(r)


def contact_power(force, current, *, law: ContactResistanceLaw | None = None, contact_loss: str = "arc"):
    """Power dissipated at the pantograph contact [W].

    Parameters
    ----------
    force : float or array
        Contact force F [N].
    current : float or array
        Current magnitude through the contact (broadcast with ``force``) [A].
    law : ContactResistanceLaw, optional
        Contact law and arc voltage; defaults to :class:`ContactResistanceLaw()`.
    contact_loss : {"arc", "open"}
        Treatment of ``F <= 0``: ``"arc"`` (default) gives the arc power ``U_arc |I|``;
        ``"open"`` assumes the current is interrupted without an arc (power 0).

    Returns
    -------
    float or array
        ``I^2 R(F)`` where F > 0 (Eq. 14 with Holm's law), the contact-loss power elsewhere [W].
    """
    law = law or ContactResistanceLaw()
    if contact_loss not in ("arc", "open"):
        raise ParameterError(
            f"unknown contact_loss '{contact_loss}'{did_you_mean(contact_loss, ['arc', 'open'])}; allowed: arc, open"
        )
    f = _array(force, "force", "N")
    i = np.abs(_array(current, "current", "A"))
    f, i = np.broadcast_arrays(f, i)
    in_contact = f > 0
    r = np.asarray(law.resistance(np.where(in_contact, f, law.reference_force)))
    joule = i**2 * r
    lost = law.arc_voltage * i if contact_loss == "arc" else np.zeros_like(i)
    return _scalar_or_array(np.where(in_contact, joule, lost))


@dataclass(frozen=True)
class ContactHeating:
    """Mean power at the contact over a contact-force record (all powers in watts).

    Attributes
    ----------
    mean_power_W : float
        Mean total power, Joule plus arc [W].
    mean_joule_power_W : float
        Mean of ``I^2 R(F)`` over the record, counting contact-loss samples as 0 [W].
    mean_arc_power_W : float
        Mean of the contact-loss power (``U_arc |I|`` during loss) over the record [W].
    power_at_mean_force_W : float
        ``mean(I^2) R(mean F)``: what a steady force equal to the mean would dissipate [W].
    jensen_ratio : float
        ``mean_power_W / power_at_mean_force_W`` (>= 1 for a convex R(F) and no loss) [-].
    mean_contact_resistance_ohm : float
        Mean of R(F) over the samples in contact [ohm].
    contact_loss_fraction : float
        Fraction of samples with F <= 0 [-].
    contact_loss : str
        Contact-loss treatment used ("arc" or "open").
    """

    mean_power_W: float
    mean_joule_power_W: float
    mean_arc_power_W: float
    power_at_mean_force_W: float
    jensen_ratio: float
    mean_contact_resistance_ohm: float
    contact_loss_fraction: float
    contact_loss: str

    def to_dict(self) -> dict:
        """Plain dict (JSON-ready)."""
        return asdict(self)

    def summary(self) -> str:
        """One-paragraph human-readable summary."""
        return (
            f"mean contact power {self.mean_power_W:.4g} W (Joule {self.mean_joule_power_W:.4g} W, "
            f"arc {self.mean_arc_power_W:.4g} W); at the mean force {self.power_at_mean_force_W:.4g} W "
            f"(ratio {self.jensen_ratio:.4g}); contact loss {100 * self.contact_loss_fraction:.3g} % of samples"
        )


def mean_contact_power(force, current, *, law: ContactResistanceLaw | None = None, contact_loss: str = "arc") -> ContactHeating:
    """Mean power at the contact over a uniformly sampled contact-force record.

    Parameters
    ----------
    force : array, shape (n,)
        Contact-force record F(t) [N], uniformly sampled (e.g. from the ROM, paper Eq. 6).
    current : float or array, shape (n,)
        Current magnitude, constant or one value per sample [A].
    law : ContactResistanceLaw, optional
        Contact law; defaults to :class:`ContactResistanceLaw()`.
    contact_loss : {"arc", "open"}
        Treatment of F <= 0, see :func:`contact_power`.

    Returns
    -------
    ContactHeating
        The mean power and its split; ``power_at_mean_force_W`` is NaN if the mean force is
        not positive.

    Notes
    -----
    For F > 0, ``R(F) = R0 (F0/F)^n`` is convex, so by Jensen's inequality
    ``mean R(F) >= R(mean F)``: a fluctuating force dissipates more than a steady one with
    the same mean, before any contact loss (paper Section 3.3: unstable contact intensifies
    heating).
    """
    law = law or ContactResistanceLaw()
    f = _array(force, "force", "N")
    if f.ndim != 1 or f.size < 1:
        raise ParameterError("force: must be a 1-D record with at least one sample [N]")
    i = np.broadcast_to(np.abs(_array(current, "current", "A")), f.shape)
    p = np.asarray(contact_power(f, i, law=law, contact_loss=contact_loss))
    lost = f <= 0
    joule = np.where(lost, 0.0, p)
    arc = np.where(lost, p, 0.0)
    f_mean = float(f.mean())
    at_mean = float(np.mean(i**2) * law.resistance(f_mean)) if f_mean > 0 else math.nan
    total = float(p.mean())
    r_contact = np.asarray(law.resistance(f[~lost])) if np.any(~lost) else np.array([math.inf])
    return ContactHeating(
        mean_power_W=total,
        mean_joule_power_W=float(joule.mean()),
        mean_arc_power_W=float(arc.mean()),
        power_at_mean_force_W=at_mean,
        jensen_ratio=total / at_mean if at_mean and math.isfinite(at_mean) else math.nan,
        mean_contact_resistance_ohm=float(r_contact.mean()),
        contact_loss_fraction=float(lost.mean()),
        contact_loss=contact_loss,
    )


# --------------------------------------------------------------------------------------------
# Contact-wire heat balance (linerate)
# --------------------------------------------------------------------------------------------


class ContactWire(ParameterSet):
    """Thermal and electrical data of the contact wire; defaults: a CTMH-120-like CuMg wire.

    - ``resistance_20c``: 0.2113 ohm/km, CTMH-120 (TB/T 2809-2017 as quoted in standards.md).
    - ``temperature_coefficient``: 0.00267 1/K, *derived* (assumption) from Matthiessen's rule,
      see :data:`CTMH120_TEMPERATURE_COEFFICIENT`. AC skin effect at 50 Hz is neglected
      (skin depth ~11 mm exceeds the ~6.5 mm radius), so R_AC ~ R_DC (assumption).
    - ``diameter``: 12.9 mm, assumption: the overall size of a 120 mm^2 grooved contact-wire
      profile (EN 50149 AC-120, recollection); the circle of equal area would be 12.4 mm. The
      grooved profile is treated as a round wire of this diameter for convection, radiation and
      solar gain.
    - ``emissivity`` and ``solar_absorptivity``: 0.5, assumption (the values of the IEEE
      738-2012 worked example; CIGRE TB 601 suggests about 0.8-0.9 for weathered conductors;
      a polished, worn running surface is lower).
    """

    resistance_20c: float = quantity(
        CTMH120_RESISTANCE_20C, unit="ohm/m", gt=0, description="Resistance per length at 20 degC (TB/T 2809)"
    )
    temperature_coefficient: float = quantity(
        CTMH120_TEMPERATURE_COEFFICIENT, unit="1/K", ge=0, lt=0.01, description="Resistance temperature coefficient at 20 degC"
    )
    diameter: float = quantity(12.9e-3, unit="m", gt=0, lt=0.1, description="Equivalent outer diameter (assumption)")
    emissivity: float = quantity(0.5, unit="-", gt=0, le=1, description="Surface emissivity (assumption)")
    solar_absorptivity: float = quantity(0.5, unit="-", ge=0, le=1, description="Solar absorptivity (assumption)")

    def resistance(self, temperature):
        """Resistance per length ``R20 (1 + alpha (T - 293.15 K))`` [ohm/m] at temperature [K]."""
        t = _array(temperature, "temperature", "K", gt=0)
        return _scalar_or_array(self.resistance_20c * (1.0 + self.temperature_coefficient * (t - 293.15)))


class ThermalEnvironment(ParameterSet):
    """Weather around the contact wire for the steady heat balance.

    Defaults (assumption): summer rating conditions, 40 degC air, 1 m/s wind perpendicular to
    the wire, 1000 W/m^2 global solar radiation on the wire, sea level. Ampacity ratings of
    contact wires are quoted for conditions of this kind (recollection); change them for the
    site and season studied.
    """

    air_temperature: float = quantity(313.15, unit="K", gt=173.15, lt=373.15, description="Ambient air temperature")
    wind_speed: float = quantity(1.0, unit="m/s", ge=0, le=60, description="Mean wind speed at the wire")
    wind_angle: float = quantity(
        math.pi / 2, unit="rad", ge=0, le=math.pi, description="Angle between wind and wire axis (pi/2 = perpendicular)"
    )
    solar_radiation: float = quantity(
        1000.0, unit="W/m^2", ge=0, le=1500, description="Global solar radiation intensity on the wire"
    )
    altitude: float = quantity(0.0, unit="m", ge=-500, le=6000, description="Altitude above sea level (air density)")


THERMAL_MODELS = ("ieee738", "cigre601")


def _require_linerate():
    try:
        import linerate
    except ModuleNotFoundError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the contact-wire heat balance needs the 'linerate' package: pip install 'pantodyn[thermal]'"
        ) from exc
    return linerate


def _linerate_model(wire: ContactWire, environment: ThermalEnvironment, model: str):
    """A linerate thermal model for a straight north-south span with the given weather.

    The solar term uses ``environment.solar_radiation`` directly (the model's sun-position
    computation is overridden), so no date or location is needed.
    """
    if model not in THERMAL_MODELS:
        raise ParameterError(
            f"unknown thermal model '{model}'{did_you_mean(model, THERMAL_MODELS)}; allowed: {', '.join(THERMAL_MODELS)}"
        )
    linerate = _require_linerate()
    from linerate.models.cigre601 import BaseCigre601
    from linerate.models.ieee738 import IEEE738

    t1_c, t2_c = 20.0, 150.0  # linerate interpolates R(T) linearly between two points [degC]
    conductor = linerate.Conductor(
        core_diameter=0.0,  # solid wire, no steel core
        conductor_diameter=wire.diameter,
        # CIGRE 601 roughness Rs = d / (2 (D - d)); a tiny d makes the solid wire "smooth".
        outer_layer_strand_diameter=1e-6 * wire.diameter,
        emissivity=wire.emissivity,
        solar_absorptivity=wire.solar_absorptivity,
        temperature1=t1_c,
        temperature2=t2_c,
        resistance_at_temperature1=wire.resistance(t1_c + ZERO_CELSIUS_K),
        resistance_at_temperature2=wire.resistance(t2_c + ZERO_CELSIUS_K),
        aluminium_cross_section_area=float("nan"),
        constant_magnetic_effect=None,  # no magnetic-core correction (not ACSR)
        current_density_proportional_magnetic_effect=None,
        max_magnetic_core_relative_resistance_increase=1.0,
    )
    # A span heading due north (azimuth 0), so wind_direction = angle to the wire axis.
    start = linerate.Tower(latitude=0.0, longitude=0.0, altitude=environment.altitude)
    end = linerate.Tower(latitude=0.001, longitude=0.0, altitude=environment.altitude)
    span = linerate.Span(conductor=conductor, start_tower=start, end_tower=end, num_conductors=1)
    weather = linerate.Weather(
        air_temperature=environment.air_temperature - ZERO_CELSIUS_K,
        wind_direction=environment.wind_angle,
        wind_speed=environment.wind_speed,
        ground_albedo=0.0,
        clearness_ratio=1.0,
    )
    base = IEEE738 if model == "ieee738" else BaseCigre601
    radiation = environment.solar_radiation

    class _GivenRadiation(base):
        def compute_global_radiation_intensity(self):
            return radiation

    return _GivenRadiation(span, weather, np.datetime64("2000-06-21T12:00"))


def heat_balance_terms(
    temperature,
    current,
    wire: ContactWire | None = None,
    environment: ThermalEnvironment | None = None,
    *,
    model: str = "ieee738",
) -> dict[str, np.ndarray | float]:
    """Heating and cooling terms of the contact wire at a given conductor temperature.

    Parameters
    ----------
    temperature : float or array
        Conductor temperature [K].
    current : float or array
        Current magnitude (RMS) in the wire [A].
    wire, environment : optional
        :class:`ContactWire` and :class:`ThermalEnvironment` (defaults: CTMH-120-like wire,
        summer rating weather).
    model : {"ieee738", "cigre601"}
        Convection model of ``linerate`` (IEEE Std 738-2012 or CIGRE TB 601).

    Returns
    -------
    dict
        ``joule``, ``solar``, ``convective``, ``radiative`` and ``net`` = joule + solar -
        convective - radiative, each [W/m].
    """
    wire = wire or ContactWire()
    environment = environment or ThermalEnvironment()
    t_c = _array(temperature, "temperature", "K", gt=0) - ZERO_CELSIUS_K
    i = _array(current, "current", "A", ge=0)
    m = _linerate_model(wire, environment, model)
    terms = {
        "joule": m.compute_joule_heating(t_c, i),
        "solar": m.compute_solar_heating() + 0.0 * t_c,
        "convective": m.compute_convective_cooling(t_c),
        "radiative": m.compute_radiative_cooling(t_c),
    }
    terms["net"] = terms["joule"] + terms["solar"] - terms["convective"] - terms["radiative"]
    return {k: _scalar_or_array(np.asarray(v, dtype=float)) for k, v in terms.items()}


#: Upper end of the temperature search of the steady solver [K] (500 degC: far above any
#: contact-wire limit; beyond it the wire has failed and the heat balance is meaningless).
MAX_SEARCH_TEMPERATURE_K = 773.15


def conductor_temperature(
    current,
    wire: ContactWire | None = None,
    environment: ThermalEnvironment | None = None,
    *,
    model: str = "ieee738",
    tolerance: float = 1e-4,
):
    """Steady-state contact-wire temperature from the heat balance (linerate's solver).

    Solves ``P_J(T) + P_s = P_c(T) + P_r(T)`` for T with linerate's vectorised bisection
    between the air temperature and :data:`MAX_SEARCH_TEMPERATURE_K` (IEEE Std 738-2012 /
    CIGRE TB 601 terms, see :func:`heat_balance_terms`).

    Parameters
    ----------
    current : float or array
        Current magnitude (RMS) in the wire, >= 0 [A].
    wire, environment : optional
        :class:`ContactWire`, :class:`ThermalEnvironment` (defaults as documented there).
    model : {"ieee738", "cigre601"}
        Convection model.
    tolerance : float
        Width of the final bisection bracket, > 0 [K]; the error is at most half of it.

    Returns
    -------
    float or array
        Conductor temperature [K].
    """
    wire = wire or ContactWire()
    environment = environment or ThermalEnvironment()
    i = _array(current, "current", "A", ge=0)
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise ParameterError(f"tolerance = {tolerance!r}: out of range; allowed range (0, inf) [K]")
    m = _linerate_model(wire, environment, model)
    t_air_c = environment.air_temperature - ZERO_CELSIUS_K
    t_max_c = MAX_SEARCH_TEMPERATURE_K - ZERO_CELSIUS_K
    too_hot = np.asarray(m.compute_heat_balance(t_max_c, i)) > 0
    if np.any(too_hot):
        worst = float(np.max(i[too_hot]) if i.ndim else i)
        raise ParameterError(
            f"current = {worst!r}: conductor temperature would exceed {MAX_SEARCH_TEMPERATURE_K:g} K; "
            f"allowed range below the ampacity at that temperature [A]"
        )
    from linerate.solver import bisect

    t_c = bisect(lambda t: m.compute_heat_balance(t, i), np.full(i.shape, t_air_c), np.full(i.shape, t_max_c), tolerance)
    return _scalar_or_array(np.asarray(t_c, dtype=float) + ZERO_CELSIUS_K)


def steady_state_ampacity(
    max_temperature: float,
    wire: ContactWire | None = None,
    environment: ThermalEnvironment | None = None,
    *,
    model: str = "ieee738",
    tolerance: float = 0.01,
) -> float:
    """Current that heats the wire to ``max_temperature`` in steady state (linerate) [A].

    Parameters
    ----------
    max_temperature : float
        Allowed conductor temperature, above the air temperature [K].
    wire, environment : optional
        As in :func:`conductor_temperature`.
    model : {"ieee738", "cigre601"}
        Convection model.
    tolerance : float
        Current tolerance of the bisection, > 0 [A].

    Returns
    -------
    float
        Steady-state ampacity [A]; 0 if solar heating alone exceeds the limit.
    """
    wire = wire or ContactWire()
    environment = environment or ThermalEnvironment()
    _array(max_temperature, "max_temperature", "K", gt=environment.air_temperature)
    m = _linerate_model(wire, environment, model)
    return float(m.compute_steady_state_ampacity(max_temperature - ZERO_CELSIUS_K, tolerance=tolerance))


# --------------------------------------------------------------------------------------------
# Arrhenius acceleration
# --------------------------------------------------------------------------------------------


class ArrheniusAcceleration(ParameterSet):
    """Arrhenius acceleration ``AF = exp(Ea / k_B (1/T_ref - 1/T))``; call it with T [K].

    Defaults are assumptions (see :data:`DEFAULT_ACTIVATION_ENERGY_EV` and
    :data:`DEFAULT_REFERENCE_TEMPERATURE_K`). AF = 1 at T_ref, > 1 above it, < 1 below.
    """

    activation_energy: float = quantity(
        DEFAULT_ACTIVATION_ENERGY_EV, unit="eV", gt=0, le=5, description="Activation energy Ea (assumption)"
    )
    reference_temperature: float = quantity(
        DEFAULT_REFERENCE_TEMPERATURE_K, unit="K", gt=0, description="Temperature at which the base rates hold"
    )

    def __call__(self, temperature):
        """Acceleration factor [-] at ``temperature`` [K]."""
        return arrhenius_acceleration_factor(
            temperature, activation_energy=self.activation_energy, reference_temperature=self.reference_temperature
        )


def arrhenius_acceleration_factor(
    temperature,
    *,
    activation_energy: float = DEFAULT_ACTIVATION_ENERGY_EV,
    reference_temperature: float = DEFAULT_REFERENCE_TEMPERATURE_K,
):
    """Arrhenius acceleration factor ``AF = exp(Ea / k_B * (1/T_ref - 1/T))``.

    Parameters
    ----------
    temperature : float or array
        Absolute temperature T, > 0 [K].
    activation_energy : float
        Ea, > 0 [eV] (default 0.7 eV, assumption).
    reference_temperature : float
        T_ref, > 0 [K] (default 293.15 K).

    Returns
    -------
    float or array
        AF [-]: 1 at T_ref, strictly increasing in T. Multiply a degradation rate or a
        failure rate by it (paper Section 3.3: thermal effects as degradation accelerators).
    """
    ArrheniusAcceleration(activation_energy=activation_energy, reference_temperature=reference_temperature)
    t = _array(temperature, "temperature", "K", gt=0)
    return _scalar_or_array(np.exp(activation_energy / BOLTZMANN_EV_PER_K * (1.0 / reference_temperature - 1.0 / t)))


@dataclass(frozen=True)
class ThermalAssessment:
    """Steady contact-wire temperature and the acceleration factor it implies.

    Attributes
    ----------
    current_A : float
        Current in the wire [A].
    conductor_temperature_K, air_temperature_K : float
        Steady conductor temperature and ambient air temperature [K].
    joule_W_per_m, solar_W_per_m, convective_W_per_m, radiative_W_per_m : float
        Heat-balance terms at the steady temperature [W/m].
    acceleration_factor : float
        Arrhenius AF at the conductor temperature [-].
    activation_energy_eV : float
        Ea used [eV].
    reference_temperature_K : float
        T_ref used [K].
    model : str
        linerate convection model ("ieee738" or "cigre601").
    """

    current_A: float
    conductor_temperature_K: float
    air_temperature_K: float
    joule_W_per_m: float
    solar_W_per_m: float
    convective_W_per_m: float
    radiative_W_per_m: float
    acceleration_factor: float
    activation_energy_eV: float
    reference_temperature_K: float
    model: str

    def to_dict(self) -> dict:
        """Plain dict (JSON-ready)."""
        return asdict(self)

    def summary(self) -> str:
        """One-line human-readable summary."""
        return (
            f"{self.current_A:g} A -> contact wire {self.conductor_temperature_K:.2f} K "
            f"({self.conductor_temperature_K - ZERO_CELSIUS_K:.1f} degC, {self.model}); "
            f"Arrhenius AF = {self.acceleration_factor:.4g} (Ea {self.activation_energy_eV:g} eV, "
            f"T_ref {self.reference_temperature_K:g} K)"
        )


def assess_thermal_acceleration(
    current: float,
    wire: ContactWire | None = None,
    environment: ThermalEnvironment | None = None,
    arrhenius: ArrheniusAcceleration | None = None,
    *,
    model: str = "ieee738",
) -> ThermalAssessment:
    """Current -> steady contact-wire temperature -> Arrhenius acceleration factor.

    Parameters
    ----------
    current : float
        Current magnitude (RMS) in the contact wire, >= 0 [A].
    wire, environment, arrhenius : optional
        :class:`ContactWire`, :class:`ThermalEnvironment`, :class:`ArrheniusAcceleration`.
    model : {"ieee738", "cigre601"}
        linerate convection model.

    Returns
    -------
    ThermalAssessment
        Use ``acceleration_factor`` for a degradation history
        (``history.with_acceleration(af)``) and for a failure rate
        (``PowerLawFailureRate(acceleration_factor=af)``).
    """
    wire = wire or ContactWire()
    environment = environment or ThermalEnvironment()
    arrhenius = arrhenius or ArrheniusAcceleration()
    t = float(conductor_temperature(float(current), wire, environment, model=model))
    terms = heat_balance_terms(t, float(current), wire, environment, model=model)
    return ThermalAssessment(
        current_A=float(current),
        conductor_temperature_K=t,
        air_temperature_K=environment.air_temperature,
        joule_W_per_m=float(terms["joule"]),
        solar_W_per_m=float(terms["solar"]),
        convective_W_per_m=float(terms["convective"]),
        radiative_W_per_m=float(terms["radiative"]),
        acceleration_factor=float(arrhenius(t)),
        activation_energy_eV=arrhenius.activation_energy,
        reference_temperature_K=arrhenius.reference_temperature,
        model=model,
    )
