"""Natural frequencies of the reduced model: the paper's uncoupled Eq. (11) and the coupled
two-degree-of-freedom modes of Eqs. (4)-(6) in contact."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pantodyn.rom.model import state_matrices
from pantodyn.rom.parameters import ROMParameters


def uncoupled_natural_frequency(params: ROMParameters) -> float:
    """omega_n = sqrt(k_c / m_c) of the contact-wire coordinate alone, paper Eq. (11) [rad/s].

    This is the frequency of paper Table 2: the contact wire without the pantograph.
    ``params`` are the structural parameters (k_c [N/m], m_c [kg]).
    """
    return float(np.sqrt(params.k_c / params.m_c))


@dataclass(frozen=True)
class CoupledModes:
    """Modes of the coupled pantograph-contact wire system in permanent contact.

    Attributes
    ----------
    undamped_frequencies_rad_s : ndarray (2,)
        Natural frequencies of the undamped system, sqrt of eig(M^-1 K) [rad/s].
    natural_frequencies_rad_s : ndarray (2,)
        |lambda| of the damped eigenvalues [rad/s].
    damped_frequencies_rad_s : ndarray (2,)
        |Im lambda| (0 for an overdamped mode) [rad/s].
    damping_ratios : ndarray (2,)
        -Re lambda / |lambda| [-].
    """

    undamped_frequencies_rad_s: np.ndarray
    natural_frequencies_rad_s: np.ndarray
    damped_frequencies_rad_s: np.ndarray
    damping_ratios: np.ndarray


def coupled_modes(params: ROMParameters, k_c: float | None = None) -> CoupledModes:
    """Coupled modes of Eqs. (4)-(6) with the contact closed (bilateral, Eq. 6).

    Parameters
    ----------
    params : ROMParameters
        Structural parameters.
    k_c : float, optional
        Contact-wire stiffness to use instead of ``params.k_c`` [N/m].
    """
    k = params.k_c if k_c is None else k_c
    A, _ = state_matrices(params, k, in_contact=True)
    mass = np.array([params.m_c, params.m_p])
    K = -A[2:, :2] * mass[:, None]
    undamped = np.sqrt(np.sort(np.linalg.eigvals(K / mass[:, None]).real))
    lam = np.linalg.eigvals(A)
    complex_roots = sorted((r for r in lam if r.imag > 1e-12 * abs(r)), key=abs)
    real_roots = sorted(r.real for r in lam if abs(r.imag) <= 1e-12 * abs(r))
    wn, wd, zeta = [], [], []
    for r in complex_roots:
        wn.append(abs(r))
        wd.append(abs(r.imag))
        zeta.append(-r.real / abs(r))
    for r1, r2 in zip(real_roots[::2], real_roots[1::2]):  # overdamped pairs
        w = np.sqrt(r1 * r2)
        wn.append(w)
        wd.append(0.0)
        zeta.append(-(r1 + r2) / (2 * w))
    order = np.argsort(wn)
    return CoupledModes(
        undamped_frequencies_rad_s=undamped,
        natural_frequencies_rad_s=np.asarray(wn)[order],
        damped_frequencies_rad_s=np.asarray(wd)[order],
        damping_ratios=np.asarray(zeta)[order],
    )


@dataclass(frozen=True)
class StaticLoadTest:
    """Result of a static load test on the contact-wire coordinate (paper Eq. 10).

    Attributes
    ----------
    force_N : float
        Applied static force on the contact wire [N].
    deflection_m : float
        Static deflection of the contact-wire coordinate [m].
    equivalent_stiffness_N_per_m : float
        k_eq = F / delta [N/m].
    natural_frequency_rad_s : float
        omega_n = sqrt(k_eq / m_c), paper Eq. (11) [rad/s].
    """

    force_N: float
    deflection_m: float
    equivalent_stiffness_N_per_m: float
    natural_frequency_rad_s: float


def static_load_test(params: ROMParameters, force: float = 100.0) -> StaticLoadTest:
    """k_eq = F / delta of the contact-wire coordinate by a static load test (Eqs. 10-11).

    The force is applied as a static generalised load on x_c with the pantograph removed
    (free branch of Eqs. 4-6) and the deflection is solved from the model's own static
    equations, the same route :func:`pantodyn.studies.stiffness.static_stiffness_profile`
    takes on the finite-element line.

    Parameters
    ----------
    params : ROMParameters
        Structural parameters (a degraded k_c gives the degraded k_eq).
    force : float
        Test force [N], non-zero.
    """
    from pantodyn.degradation import equivalent_stiffness
    from pantodyn.errors import ParameterError
    from pantodyn.rom.model import static_equilibrium

    if not (np.isfinite(force) and force != 0):
        raise ParameterError(f"force = {force!r}: must be finite and non-zero [N]")
    unloaded = params.replace(F_up=0.0)
    # the wire raised 1 m above the head (y0 = +1 m) keeps the bodies apart: wire alone
    z, in_contact = static_equilibrium(unloaded, params.k_c, np.array([force, 0.0, 1.0, 0.0]))
    assert not in_contact
    k_eq = float(equivalent_stiffness(force, z[0]))
    return StaticLoadTest(force, float(z[0]), k_eq, float(np.sqrt(k_eq / params.m_c)))
