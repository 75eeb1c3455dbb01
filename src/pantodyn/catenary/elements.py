"""Hermite-cubic tensioned Euler-Bernoulli beam elements (vertical plane), vectorised.

Each wire (contact wire, messenger wire) is a tensioned Euler-Bernoulli beam,

    rho w_tt - T w_xx + EI w_xxxx = q(x, t),

discretised with two-node Hermite cubic elements (DOFs per node: vertical displacement w [m]
and slope theta = w_x [rad]). The element matrices are the classical ones (e.g. Przemieniecki,
*Theory of Matrix Structural Analysis*, 1968, ch. 5 and 11; Cook et al., *Concepts and
Applications of Finite Element Analysis*, 4th ed., 2002, Sections 2.4 and 18.2):

- elastic bending stiffness EI / l^3 [[12, 6l, -12, 6l], ...],
- geometric (tension) stiffness T / (30 l) [[36, 3l, -36, 3l], ...] - the exact Galerkin
  discretisation of int T w_x dw_x dx with cubic shape functions,
- consistent mass rho l / 420 [[156, 22l, 54, -13l], ...],
- consistent load vector of a uniform load q: q l [1/2, l/12, 1/2, -l/12].

The element DOF order is (w_1, theta_1, w_2, theta_2). Everything here is a pure function of
numpy arrays (one row per element), so a whole wire is assembled without a Python loop.
"""

from __future__ import annotations

import numpy as np


def shape_functions(xi, length):
    """Hermite cubic shape functions N_1..N_4 at local coordinate xi in [0, 1].

    Parameters
    ----------
    xi : float or array
        Local coordinate (x - x_1) / l [-].
    length : float or array
        Element length l [m].

    Returns
    -------
    array, shape (..., 4)
        (N_1, N_2, N_3, N_4) multiplying (w_1 [m], theta_1 [rad], w_2 [m], theta_2 [rad]).
    """
    xi = np.asarray(xi, dtype=float)
    length = np.asarray(length, dtype=float)
    xi2, xi3 = xi * xi, xi * xi * xi
    return np.stack(
        [
            1.0 - 3.0 * xi2 + 2.0 * xi3,
            length * (xi - 2.0 * xi2 + xi3),
            3.0 * xi2 - 2.0 * xi3,
            length * (xi3 - xi2),
        ],
        axis=-1,
    )


def bending_stiffness_matrices(length, bending_stiffness):
    """Elastic bending stiffness matrices EI/l^3 [...] of n elements, shape (n, 4, 4) [N/m, N, N m].

    Parameters
    ----------
    length : array, shape (n,)
        Element lengths [m].
    bending_stiffness : float or array
        EI [N m^2].
    """
    l = np.asarray(length, dtype=float)
    c = np.broadcast_to(np.asarray(bending_stiffness, dtype=float), l.shape) / l**3
    k = np.empty(l.shape + (4, 4))
    k[:, 0, 0], k[:, 0, 1], k[:, 0, 2], k[:, 0, 3] = 12.0, 6.0 * l, -12.0, 6.0 * l
    k[:, 1, 1], k[:, 1, 2], k[:, 1, 3] = 4.0 * l * l, -6.0 * l, 2.0 * l * l
    k[:, 2, 2], k[:, 2, 3] = 12.0, -6.0 * l
    k[:, 3, 3] = 4.0 * l * l
    _symmetrise(k)
    return k * c[:, None, None]


def geometric_stiffness_matrices(length, tension):
    """Geometric (axial tension) stiffness matrices T/(30 l) [...], shape (n, 4, 4).

    Parameters
    ----------
    length : array, shape (n,)
        Element lengths [m].
    tension : float or array
        Axial tension T [N] (positive in tension).
    """
    l = np.asarray(length, dtype=float)
    c = np.broadcast_to(np.asarray(tension, dtype=float), l.shape) / (30.0 * l)
    k = np.empty(l.shape + (4, 4))
    k[:, 0, 0], k[:, 0, 1], k[:, 0, 2], k[:, 0, 3] = 36.0, 3.0 * l, -36.0, 3.0 * l
    k[:, 1, 1], k[:, 1, 2], k[:, 1, 3] = 4.0 * l * l, -3.0 * l, -(l * l)
    k[:, 2, 2], k[:, 2, 3] = 36.0, -3.0 * l
    k[:, 3, 3] = 4.0 * l * l
    _symmetrise(k)
    return k * c[:, None, None]


def consistent_mass_matrices(length, mass_per_length):
    """Consistent mass matrices rho l/420 [...], shape (n, 4, 4) [kg, kg m, kg m^2].

    Parameters
    ----------
    length : array, shape (n,)
        Element lengths [m].
    mass_per_length : float or array
        rho [kg/m].
    """
    l = np.asarray(length, dtype=float)
    c = np.broadcast_to(np.asarray(mass_per_length, dtype=float), l.shape) * l / 420.0
    m = np.empty(l.shape + (4, 4))
    m[:, 0, 0], m[:, 0, 1], m[:, 0, 2], m[:, 0, 3] = 156.0, 22.0 * l, 54.0, -13.0 * l
    m[:, 1, 1], m[:, 1, 2], m[:, 1, 3] = 4.0 * l * l, 13.0 * l, -3.0 * l * l
    m[:, 2, 2], m[:, 2, 3] = 156.0, -22.0 * l
    m[:, 3, 3] = 4.0 * l * l
    _symmetrise(m)
    return m * c[:, None, None]


def uniform_load_vectors(length, load_per_length):
    """Consistent nodal loads of a uniform load q, shape (n, 4) [N, N m].

    Parameters
    ----------
    length : array, shape (n,)
        Element lengths [m].
    load_per_length : float or array
        q [N/m] (positive upwards).
    """
    l = np.asarray(length, dtype=float)
    q = np.broadcast_to(np.asarray(load_per_length, dtype=float), l.shape)
    return np.stack([0.5 * q * l, q * l * l / 12.0, 0.5 * q * l, -q * l * l / 12.0], axis=-1)


def _symmetrise(k: np.ndarray) -> None:
    for i in range(4):
        for j in range(i):
            k[:, i, j] = k[:, j, i]
