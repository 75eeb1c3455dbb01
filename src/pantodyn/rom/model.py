"""State-space form of the two-coordinate model, paper Eqs. (4)-(6).

State z = [x_c, x_p, v_c, v_p] (contact-wire and pantograph-head displacement [m] and
velocity [m/s], upward positive, measured from the unloaded rest positions).
Input u = [Q_w, F_up, y0, dy0/dt]: generalised wind force on the contact-wire coordinate
[N], pantograph uplift [N], contact-wire height irregularity at the contact point [m] and
its rate [m/s].

Eq. (4)  m_c x_c'' + c_c x_c' + k_c(x) x_c = Q_w + F_int
Eq. (5)  m_p x_p'' + c_p x_p' + k_p x_p     = F_up - F_int
Eq. (6)  F_int = k_int (x_p - x_c - y0) + c_int (x_p' - x_c' - y0')

``in_contact=False`` gives the free-flight system of the unilateral law (F_int = 0).
"""

from __future__ import annotations

import numpy as np

from pantodyn.rom.parameters import ROMParameters

N_STATES = 4
N_INPUTS = 4


def state_matrices(params: ROMParameters, k_c: float | np.ndarray, in_contact: bool = True):
    """Continuous-time state matrices A (…, 4, 4) and B (4, 4) of Eqs. (4)-(6).

    Parameters
    ----------
    params : ROMParameters
        Structural parameters.
    k_c : float or array
        Current contact-wire stiffness k_c(x) [N/m]; an array gives a stack of A matrices.
    in_contact : bool
        Contact branch (Eq. 6 active) or free flight (F_int = 0).

    Returns
    -------
    A : ndarray, shape (..., 4, 4) [1/s, 1/s^2]
    B : ndarray, shape (4, 4)
    """
    p = params
    k_c = np.asarray(k_c, dtype=float)
    k_i, c_i = (p.k_int, p.c_int) if in_contact else (0.0, 0.0)
    A = np.zeros(k_c.shape + (N_STATES, N_STATES))
    A[..., 0, 2] = 1.0
    A[..., 1, 3] = 1.0
    A[..., 2, 0] = -(k_c + k_i) / p.m_c
    A[..., 2, 1] = k_i / p.m_c
    A[..., 2, 2] = -(p.c_c + c_i) / p.m_c
    A[..., 2, 3] = c_i / p.m_c
    A[..., 3, 0] = k_i / p.m_p
    A[..., 3, 1] = -(p.k_p + k_i) / p.m_p
    A[..., 3, 2] = c_i / p.m_p
    A[..., 3, 3] = -(p.c_p + c_i) / p.m_p
    B = np.zeros((N_STATES, N_INPUTS))
    B[2, 0] = 1.0 / p.m_c
    B[3, 1] = 1.0 / p.m_p
    B[2, 2], B[2, 3] = -k_i / p.m_c, -c_i / p.m_c
    B[3, 2], B[3, 3] = k_i / p.m_p, c_i / p.m_p
    return A, B


def contact_force_map(params: ROMParameters) -> tuple[np.ndarray, np.ndarray]:
    """Row vectors (C, D) with F_int = C z + D u on the contact branch (Eq. 6) [N/m, N s/m]."""
    C = np.array([-params.k_int, params.k_int, -params.c_int, params.c_int])
    D = np.array([0.0, 0.0, -params.k_int, -params.c_int])
    return C, D


def penetration_map() -> tuple[np.ndarray, np.ndarray]:
    """Row vectors (C, D) with penetration delta = x_p - x_c - y0 = C z + D u [-]."""
    return np.array([-1.0, 1.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0, 0.0])


def static_equilibrium(params: ROMParameters, k_c: float, u: np.ndarray) -> tuple[np.ndarray, bool]:
    """Static state under constant input u, and whether it is in contact.

    With k_p = 0 and no other load the result is x_c = F_up / k_c, F_int = F_up.
    The contact branch is used when it gives F_int > 0, else the free branch.
    """
    for in_contact in (True, False):
        A, B = state_matrices(params, k_c, in_contact)
        K = -A[2:, :2] * np.array([[params.m_c], [params.m_p]])
        rhs = (B @ u)[2:] * np.array([params.m_c, params.m_p])
        x = np.linalg.solve(K, rhs) if np.linalg.cond(K) < 1e14 else np.linalg.lstsq(K, rhs, rcond=None)[0]
        z = np.concatenate([x, [0.0, 0.0]])
        if not in_contact:
            return z, False
        C, D = contact_force_map(params)
        if C @ z + D @ u > 0:
            return z, True
    raise AssertionError("unreachable")
