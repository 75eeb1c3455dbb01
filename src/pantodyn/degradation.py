"""Stiffness degradation of the contact-wire suspension (framework paper Section 3.2, Eqs. 10-11).

The paper represents structural degradation (wear, loosening of connections, creep, damaged
supports) as a *uniform, spanwise-averaged* loss of the equivalent modal stiffness ``k_c`` of
the dominant contact-wire coordinate, expressed as a percentage of its undegraded value.
Localised defects (a single failed dropper, a loose clamp) change the *distribution* of
compliance, not its average, and are outside this description (paper Sections 3.2 and 4).

Three layers, as everywhere in pantodyn:

1. pure vectorised functions: :func:`degraded_stiffness`, :func:`stiffness_loss_percent`,
   :func:`equivalent_stiffness` (Eq. 10), :func:`natural_frequency` (Eq. 11),
   :func:`equivalent_age`;
2. small frozen history objects ``k(t)`` over an operating life, callable and vectorised in
   ``t``: :class:`ConstantStiffness`, :class:`LinearDegradation`,
   :class:`ExponentialDegradation`, :class:`TabulatedDegradation`,
   :class:`CallableDegradation`;
3. :func:`degradation_history` builds one of them by name (what the CLI uses).

Acceleration factor
-------------------
Every history carries an ``acceleration_factor`` AF >= 0 (e.g. the Arrhenius factor of
:func:`pantodyn.thermal.arrhenius_acceleration_factor`, paper Section 3.3: electrical-thermal
effects act as degradation accelerators). It scales the degradation *rate*: if ``h(a)`` is the
stiffness after an (equivalent) age ``a`` at reference conditions, the accelerated history is

    k(t) = h(AF * t),

so ``dk/dt = AF * h'(AF t)`` for every history type, parametric or user-defined. For an
acceleration factor that varies in time, integrate it to an equivalent age with
:func:`equivalent_age` and evaluate the history at that age with ``acceleration_factor=1``.

All times are in seconds from the start of the operating life, stiffnesses in N/m.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from pydantic import Field

from pantodyn.errors import ParameterError, did_you_mean
from pantodyn.parameters import ParameterSet, quantity

#: Default upper limit of the loss of a linear history [%]. Assumption: a linear law would
#: reach zero stiffness (and an infinite failure rate) in finite time; it is held at 99 %.
DEFAULT_MAX_LOSS_PERCENT = 99.0


# --------------------------------------------------------------------------------------------
# Layer 1: pure functions
# --------------------------------------------------------------------------------------------


def _as_array(value: Any, name: str, unit: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name}: must be finite everywhere; allowed range any finite value [{unit}]")
    return arr


def _check_range(arr: np.ndarray, name: str, unit: str, *, gt=None, ge=None, lt=None, le=None) -> None:
    """Raise ParameterError naming the first offending value of ``arr`` and the range."""
    bad = np.zeros(arr.shape, dtype=bool)
    if gt is not None:
        bad |= arr <= gt
    if ge is not None:
        bad |= arr < ge
    if lt is not None:
        bad |= arr >= lt
    if le is not None:
        bad |= arr > le
    if np.any(bad):
        value = float(arr[bad].flat[0])
        low = f"({gt:g}" if gt is not None else f"[{ge:g}" if ge is not None else "(-inf"
        high = f"{lt:g})" if lt is not None else f"{le:g}]" if le is not None else "inf)"
        raise ParameterError(f"{name} = {value!r}: out of range; allowed range {low}, {high} [{unit}]")


def degraded_stiffness(initial_stiffness, loss_percent):
    """Stiffness after a uniform, spanwise-averaged loss (paper Section 3.2, Table 2).

    ``k = k0 * (1 - loss_percent / 100)``.

    Parameters
    ----------
    initial_stiffness : float or array
        Undegraded equivalent stiffness k0 of the contact-wire coordinate, > 0 [N/m].
    loss_percent : float or array
        Stiffness loss as a percentage of k0, in [0, 100) [%].

    Returns
    -------
    float or array
        Degraded stiffness [N/m] (broadcast of the inputs).

    Examples
    --------
    Paper Table 2: 1200 N/m with 10, 20, 30 % loss gives 1080, 960, 840 N/m.
    """
    k0 = _as_array(initial_stiffness, "initial_stiffness", "N/m")
    loss = _as_array(loss_percent, "loss_percent", "%")
    _check_range(k0, "initial_stiffness", "N/m", gt=0)
    _check_range(loss, "loss_percent", "%", ge=0, lt=100)
    out = k0 * (1.0 - loss / 100.0)
    return float(out) if out.ndim == 0 else out


def stiffness_loss_percent(initial_stiffness, stiffness):
    """Stiffness loss ``100 * (1 - k / k0)`` [%] (inverse of :func:`degraded_stiffness`).

    Parameters
    ----------
    initial_stiffness : float or array
        Undegraded stiffness k0, > 0 [N/m].
    stiffness : float or array
        Current stiffness k, > 0 [N/m].

    Returns
    -------
    float or array
        Loss as a percentage of k0 [%]; negative if the stiffness has increased.
    """
    k0 = _as_array(initial_stiffness, "initial_stiffness", "N/m")
    k = _as_array(stiffness, "stiffness", "N/m")
    _check_range(k0, "initial_stiffness", "N/m", gt=0)
    _check_range(k, "stiffness", "N/m", gt=0)
    out = 100.0 * (1.0 - k / k0)
    return float(out) if out.ndim == 0 else out


def equivalent_stiffness(force, deflection):
    """Equivalent stiffness ``k_eq = F / delta`` (paper Eq. 10).

    Parameters
    ----------
    force : float or array
        Static force applied to the suspension [N].
    deflection : float or array
        Deflection produced by that force in the same direction, non-zero [m].

    Returns
    -------
    float or array
        Equivalent stiffness [N/m].
    """
    f = _as_array(force, "force", "N")
    d = _as_array(deflection, "deflection", "m")
    if np.any(d == 0):
        raise ParameterError("deflection = 0.0: must be non-zero; allowed range (-inf, 0) or (0, inf) [m]")
    out = f / d
    return float(out) if out.ndim == 0 else out


def natural_frequency(stiffness, mass):
    """Undamped natural (angular) frequency ``omega_n = sqrt(k_eq / m)`` (paper Eq. 11).

    Parameters
    ----------
    stiffness : float or array
        Equivalent stiffness k_eq, > 0 [N/m].
    mass : float or array
        Equivalent (modal) mass m, > 0 [kg].

    Returns
    -------
    float or array
        Natural frequency omega_n [rad/s]. Divide by 2*pi for [Hz].

    Examples
    --------
    Paper Table 2 uses m = 1.5 kg (implied by 28.28 rad/s at 1200 N/m): 1080, 960, 840 N/m
    give 26.83, 25.30, 23.66 rad/s.
    """
    k = _as_array(stiffness, "stiffness", "N/m")
    m = _as_array(mass, "mass", "kg")
    _check_range(k, "stiffness", "N/m", gt=0)
    _check_range(m, "mass", "kg", gt=0)
    out = np.sqrt(k / m)
    return float(out) if out.ndim == 0 else out


def equivalent_age(time, acceleration_factor):
    """Equivalent age ``a(t) = integral_0^t AF(tau) dtau`` of a time-varying acceleration.

    Trapezoidal rule on the given samples (exact for piecewise-linear AF). Use the result as
    the time argument of a history built with ``acceleration_factor=1``.

    Parameters
    ----------
    time : array, shape (n,)
        Increasing sample times, starting at the beginning of the life (t[0] >= 0) [s].
    acceleration_factor : float or array, shape (n,)
        Acceleration factor at each sample, >= 0 [-].

    Returns
    -------
    array, shape (n,)
        Equivalent age at reference conditions [s]; a(t[0]) = AF(t[0]) * t[0].
    """
    t = _as_array(time, "time", "s")
    if t.ndim != 1 or t.size < 1:
        raise ParameterError("time: must be a 1-D array with at least one sample [s]")
    _check_range(t, "time", "s", ge=0)
    if np.any(np.diff(t) <= 0):
        raise ParameterError("time: must be strictly increasing [s]")
    af = np.broadcast_to(_as_array(acceleration_factor, "acceleration_factor", "-"), t.shape)
    _check_range(af, "acceleration_factor", "-", ge=0)
    steps = 0.5 * (af[1:] + af[:-1]) * np.diff(t)
    return af[0] * t[0] + np.concatenate(([0.0], np.cumsum(steps)))


# --------------------------------------------------------------------------------------------
# Layer 2: degradation histories
# --------------------------------------------------------------------------------------------


class DegradationHistory(ParameterSet):
    """Base of all stiffness histories ``k(t)``; call ``history(t)`` or ``history.stiffness(t)``.

    Subclasses implement ``_stiffness_at_age(age)`` at reference conditions; the base class
    applies the acceleration factor (``age = AF * t``, see the module docstring) and checks
    the inputs and the result.
    """

    acceleration_factor: float = quantity(
        1.0, unit="-", ge=0, description="Factor on the degradation rate (k(t) = h(AF t)), e.g. Arrhenius"
    )

    def _stiffness_at_age(self, age: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def initial_stiffness_value(self) -> float:
        """Stiffness at the start of the life, k(0) [N/m]."""
        return float(self._checked(self._stiffness_at_age(np.zeros(1)))[0])

    def _checked(self, k: np.ndarray) -> np.ndarray:
        k = np.asarray(k, dtype=float)
        if not np.all(np.isfinite(k)) or np.any(k <= 0):
            bad = k[~(np.isfinite(k) & (k > 0))].flat[0]
            raise ParameterError(
                f"{type(self).__name__}: stiffness = {float(bad)!r}: out of range; allowed range (0, inf) [N/m]"
            )
        return k

    def stiffness(self, time):
        """Equivalent stiffness at the given times.

        Parameters
        ----------
        time : float or array
            Time since the start of the operating life, >= 0 [s].

        Returns
        -------
        float or array
            Stiffness k(t) [N/m], same shape as ``time``.
        """
        t = _as_array(time, "time", "s")
        _check_range(t, "time", "s", ge=0)
        k = self._checked(self._stiffness_at_age(self.acceleration_factor * t))
        k = np.broadcast_to(k, t.shape).astype(float)
        return float(k) if k.ndim == 0 else k

    __call__ = stiffness

    def loss_percent(self, time):
        """Stiffness loss ``100 (1 - k(t)/k(0))`` at the given times [%] (time in [s])."""
        k = np.asarray(self.stiffness(time), dtype=float)
        out = 100.0 * (1.0 - k / self.initial_stiffness_value)
        return float(out) if out.ndim == 0 else out

    def breakpoints(self) -> np.ndarray:
        """Times where k(t) is not smooth (kinks), for the quadrature of R(t) [s]; none here."""
        return np.empty(0)

    def with_acceleration(self, acceleration_factor: float) -> "DegradationHistory":
        """Copy of this history with another acceleration factor [-] (validated)."""
        return self.replace(acceleration_factor=acceleration_factor)


class ConstantStiffness(DegradationHistory):
    """A fixed degradation level held over the whole life: ``k(t) = k0 (1 - loss/100)``.

    This is the paper's Table 2 setting (each loss level evaluated at constant stiffness);
    the acceleration factor has no effect on a constant history.
    """

    initial_stiffness: float = quantity(1200.0, unit="N/m", gt=0, description="Undegraded stiffness k0 (paper Table 2)")
    stiffness_loss: float = quantity(0.0, unit="%", ge=0, lt=100, description="Constant stiffness loss, % of k0")

    @property
    def initial_stiffness_value(self) -> float:
        """Undegraded stiffness k0 [N/m] (losses of a constant history are relative to it)."""
        return self.initial_stiffness

    def _stiffness_at_age(self, age):
        return np.full(np.shape(age), self.initial_stiffness * (1.0 - self.stiffness_loss / 100.0))


class LinearDegradation(DegradationHistory):
    """Loss growing linearly with age: ``k(t) = k0 (1 - min(r AF t, L_max) / 100)``.

    Assumption: the loss is capped at ``max_loss`` (default 99 %) so that the stiffness never
    reaches zero; the kink at the cap is reported by the quadrature error estimate of
    :func:`pantodyn.reliability.reliability_function`.
    """

    initial_stiffness: float = quantity(1200.0, unit="N/m", gt=0, description="Undegraded stiffness k0 (paper Table 2)")
    loss_rate: float = quantity(0.0, unit="%/s", ge=0, description="Rate of stiffness loss r, % of k0 per second")
    max_loss: float = quantity(
        DEFAULT_MAX_LOSS_PERCENT, unit="%", ge=0, lt=100, description="Cap of the loss (assumption, see class)"
    )

    @classmethod
    def from_final_loss(
        cls, initial_stiffness: float, final_loss: float, duration: float, acceleration_factor: float = 1.0
    ) -> "LinearDegradation":
        """History that loses ``final_loss`` [%] of k0 [N/m] after ``duration`` [s] at AF = 1."""
        _check_range(np.asarray(float(duration)), "duration", "s", gt=0)
        _check_range(np.asarray(float(final_loss)), "final_loss", "%", ge=0, lt=100)
        return cls(
            initial_stiffness=initial_stiffness,
            loss_rate=final_loss / duration,
            acceleration_factor=acceleration_factor,
        )

    def breakpoints(self) -> np.ndarray:
        """Time at which the loss reaches the cap ``max_loss`` (a kink of k(t)) [s]."""
        rate = self.loss_rate * self.acceleration_factor
        return np.array([self.max_loss / rate]) if rate > 0 else np.empty(0)

    def _stiffness_at_age(self, age):
        loss = np.minimum(self.loss_rate * np.asarray(age), self.max_loss)
        return self.initial_stiffness * (1.0 - loss / 100.0)


class ExponentialDegradation(DegradationHistory):
    """Stiffness decaying exponentially with age: ``k(t) = k0 exp(-b AF t)``.

    The loss tends to 100 % but never reaches it, so no cap is needed.
    """

    initial_stiffness: float = quantity(1200.0, unit="N/m", gt=0, description="Undegraded stiffness k0 (paper Table 2)")
    decay_rate: float = quantity(0.0, unit="1/s", ge=0, description="Exponential decay rate b of the stiffness")

    @classmethod
    def from_final_loss(
        cls, initial_stiffness: float, final_loss: float, duration: float, acceleration_factor: float = 1.0
    ) -> "ExponentialDegradation":
        """History that loses ``final_loss`` [%] of k0 [N/m] after ``duration`` [s] at AF = 1."""
        _check_range(np.asarray(float(duration)), "duration", "s", gt=0)
        _check_range(np.asarray(float(final_loss)), "final_loss", "%", ge=0, lt=100)
        return cls(
            initial_stiffness=initial_stiffness,
            decay_rate=-math.log1p(-final_loss / 100.0) / duration,
            acceleration_factor=acceleration_factor,
        )

    def _stiffness_at_age(self, age):
        return self.initial_stiffness * np.exp(-self.decay_rate * np.asarray(age))


class TabulatedDegradation(DegradationHistory):
    """User-defined history from a sampled table (e.g. monitoring data), interpolated linearly.

    The table must start at age 0 and cover every age asked for: evaluating beyond the last
    sample raises :class:`~pantodyn.errors.ParameterError` (no silent extrapolation).
    """

    time: tuple[float, ...] = Field(description="Ages of the samples, strictly increasing from 0 [s]")
    stiffness_table: tuple[float, ...] = Field(description="Stiffness at each age, > 0 [N/m]")

    def model_post_init(self, context: Any) -> None:
        t, k = np.asarray(self.time), np.asarray(self.stiffness_table)
        if t.size < 2 or t.size != k.size:
            raise ParameterError(
                f"time, stiffness_table: need the same number (>= 2) of samples, got {t.size} and {k.size}"
            )
        if t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise ParameterError("time: must start at 0 and be strictly increasing [s]")
        _check_range(k, "stiffness_table", "N/m", gt=0)

    def breakpoints(self) -> np.ndarray:
        """Times of the interior table samples, where k(t) has kinks (ages / AF) [s]."""
        if self.acceleration_factor == 0:
            return np.empty(0)
        return np.asarray(self.time[1:-1], dtype=float) / self.acceleration_factor

    def _stiffness_at_age(self, age):
        age = np.asarray(age, dtype=float)
        if np.any(age > self.time[-1]):
            raise ParameterError(
                f"time: equivalent age {float(age.max()):g} s beyond the table (last sample {self.time[-1]:g} s); "
                "extend the table or reduce the horizon / acceleration factor"
            )
        return np.interp(age, self.time, self.stiffness_table)


class CallableDegradation(DegradationHistory):
    """User-defined history from a function ``h(age) -> stiffness``.

    ``function`` receives a float array of ages [s] (AF already applied) and must return
    stiffnesses [N/m] of the same shape, finite and > 0 (checked on every call).
    """

    function: Callable[[np.ndarray], Any] = Field(description="h(age [s]) -> stiffness [N/m], vectorised")

    def _stiffness_at_age(self, age):
        return np.asarray(self.function(np.asarray(age, dtype=float)), dtype=float)


HISTORIES = {
    "constant": ConstantStiffness,
    "linear": LinearDegradation,
    "exponential": ExponentialDegradation,
}


def degradation_history(
    kind: str,
    *,
    initial_stiffness: float = 1200.0,
    final_loss: float = 0.0,
    duration: float = 1.0,
    acceleration_factor: float = 1.0,
) -> DegradationHistory:
    """Build a named history that reaches ``final_loss`` at ``duration`` (at AF = 1).

    Parameters
    ----------
    kind : {"constant", "linear", "exponential"}
        ``constant`` holds ``final_loss`` over the whole life (paper Table 2);
        ``linear`` / ``exponential`` start undegraded and reach ``final_loss`` at ``duration``.
    initial_stiffness : float
        Undegraded stiffness k0 [N/m].
    final_loss : float
        Stiffness loss, % of k0, in [0, 100) [%].
    duration : float
        Time at which ``final_loss`` is reached, > 0 [s].
    acceleration_factor : float
        Factor on the degradation rate, >= 0 [-].

    Returns
    -------
    DegradationHistory
    """
    if kind not in HISTORIES:
        raise ParameterError(
            f"unknown degradation history '{kind}'{did_you_mean(kind, HISTORIES)}; allowed: {', '.join(HISTORIES)}"
        )
    if kind == "constant":
        return ConstantStiffness(
            initial_stiffness=initial_stiffness, stiffness_loss=final_loss, acceleration_factor=acceleration_factor
        )
    return HISTORIES[kind].from_final_loss(initial_stiffness, final_loss, duration, acceleration_factor)
