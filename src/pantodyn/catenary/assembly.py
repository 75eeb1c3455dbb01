"""Assembly of the catenary's sparse mass and stiffness matrices, gravity and Rayleigh damping.

Paper Eq. (1), M u'' + C u' + K u = f, for the line of :mod:`pantodyn.catenary.mesh`:

- contact wire and messenger: tensioned Euler-Bernoulli beams (:mod:`.elements`),
- droppers: vertical bars k (w_m - w_c) between the two wires (tension-only; the slack state
  is a nonlinear correction handled by the statics and the time integrator, so K holds every
  dropper taut),
- steady arms: vertical springs at the contact-wire supports; messenger supports: vertical
  springs at the messenger supports,
- lumped masses: clamps and half of each dropper at its two ends, steady-arm masses,
- end anchors: w of both wires held at the first and last support (rows/columns kept, see
  :attr:`~pantodyn.catenary.mesh.Mesh.constrained_dofs`),
- Rayleigh damping C = a M + b K with a, b from the modal damping ratio
  (:func:`rayleigh_coefficients`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from pantodyn.catenary import elements
from pantodyn.catenary.mesh import CW, DOFS_PER_STATION, MW, CatenaryLayout, Mesh


def rayleigh_coefficients(damping_ratio: float, f_low: float, f_high: float) -> tuple[float, float]:
    """Rayleigh coefficients (a [1/s], b [s]) with damping ratio ``damping_ratio`` at two frequencies.

    zeta(omega) = a / (2 omega) + b omega / 2 equals ``damping_ratio`` at omega_1 = 2 pi f_low
    and omega_2 = 2 pi f_high: a = 2 zeta w1 w2 / (w1 + w2), b = 2 zeta / (w1 + w2)
    (Chopra, *Dynamics of Structures*, Section 11.4). Between the two frequencies the damping
    ratio is below zeta (minimum 2 zeta sqrt(w1 w2)/(w1 + w2)), above f_high it grows
    linearly, so the spurious high-frequency FE modes are damped.

    Choice made once for the EN 50318 model (assumption, documented in the preset): f_low =
    1 Hz (about the catenary's fundamental span modes) and f_high = 20 Hz (top of the
    assessed contact-force band), so every mode that shapes the filtered contact force has a
    damping ratio between 0.43 zeta and zeta.

    Parameters
    ----------
    damping_ratio : float
        zeta [-].
    f_low, f_high : float
        Band edges [Hz].
    """
    w1, w2 = 2 * math.pi * f_low, 2 * math.pi * f_high
    return 2 * damping_ratio * w1 * w2 / (w1 + w2), 2 * damping_ratio / (w1 + w2)


def _wire_coo(mesh: Mesh, wire: str, props, with_mass: bool):
    dofs = mesh.wire_dofs(wire)
    l = mesh.element_length
    if with_mass:
        blocks = elements.consistent_mass_matrices(l, props.mass_per_length)
    else:
        blocks = elements.bending_stiffness_matrices(l, props.bending_stiffness) + elements.geometric_stiffness_matrices(
            l, props.tension
        )
    rows = np.repeat(dofs[:, :, None], 4, axis=2).ravel()
    cols = np.repeat(dofs[:, None, :], 4, axis=1).ravel()
    return rows, cols, blocks.ravel()


def wire_matrices(x_nodes, mass_per_length: float, tension: float, bending_stiffness: float):
    """Mass and stiffness of ONE tensioned beam on nodes ``x_nodes`` (DOFs w_0, theta_0, w_1, ...).

    The building block of the catenary, exposed for closed-form checks (taut string,
    tensioned beam). No boundary conditions applied.

    Parameters
    ----------
    x_nodes : array, shape (n,)
        Node positions [m], strictly increasing.
    mass_per_length, tension, bending_stiffness : float
        rho [kg/m], T [N], EI [N m^2].

    Returns
    -------
    (M, K) : scipy.sparse.csr_matrix, shape (2n, 2n)
    """
    x = np.asarray(x_nodes, dtype=float)
    l = np.diff(x)
    d = 2 * np.arange(x.size - 1)
    dofs = np.stack([d, d + 1, d + 2, d + 3], axis=1)
    rows = np.repeat(dofs[:, :, None], 4, axis=2).ravel()
    cols = np.repeat(dofs[:, None, :], 4, axis=1).ravel()
    m = elements.consistent_mass_matrices(l, mass_per_length).ravel()
    k = (elements.bending_stiffness_matrices(l, bending_stiffness) + elements.geometric_stiffness_matrices(l, tension)).ravel()
    n = 2 * x.size
    return sp.csr_matrix((m, (rows, cols)), shape=(n, n)), sp.csr_matrix((k, (rows, cols)), shape=(n, n))


def assemble(layout: CatenaryLayout, mesh: Mesh, dropper_stiffness=None):
    """Mass matrix, stiffness matrix (all droppers taut) and gravity load of the line.

    Parameters
    ----------
    layout : CatenaryLayout
        The line.
    mesh : Mesh
        Its mesh.
    dropper_stiffness : array, optional
        Dropper stiffness to use instead of ``layout.dropper_stiffness`` [N/m].

    Returns
    -------
    M, K : scipy.sparse.csr_matrix, shape (n_dof, n_dof)
        [kg] and [N/m] blocks in the interleaved DOF order; constrained DOFs not yet removed.
    gravity_force : array, shape (n_dof,)
        Consistent nodal gravity loads of wires and lumped masses [N, N m] (negative = down).
    """
    n = mesh.n_dof
    k_d = layout.dropper_stiffness if dropper_stiffness is None else np.asarray(dropper_stiffness, dtype=float)
    rows, cols, vals = [], [], []
    mrows, mcols, mvals = [], [], []
    for wire, props in (("contact", layout.contact_wire), ("messenger", layout.messenger)):
        r, c, v = _wire_coo(mesh, wire, props, with_mass=False)
        rows.append(r), cols.append(c), vals.append(v)
        r, c, v = _wire_coo(mesh, wire, props, with_mass=True)
        mrows.append(r), mcols.append(c), mvals.append(v)
    ic = DOFS_PER_STATION * mesh.dropper_station + CW
    im = DOFS_PER_STATION * mesh.dropper_station + MW
    rows += [ic, im, ic, im]
    cols += [ic, im, im, ic]
    vals += [k_d, k_d, -k_d, -k_d]
    sc = DOFS_PER_STATION * mesh.support_station + CW
    sm = DOFS_PER_STATION * mesh.support_station + MW
    rows += [sc, sm]
    cols += [sc, sm]
    vals += [layout.steady_arm_stiffness, layout.messenger_support_stiffness]
    m_drop = layout.total_dropper_mass()
    m_c = layout.contact_clamp_mass + 0.5 * m_drop
    m_m = layout.messenger_clamp_mass + 0.5 * m_drop
    mrows += [ic, im, sc]
    mcols += [ic, im, sc]
    mvals += [m_c, m_m, layout.steady_arm_mass]
    K = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    M = sp.csr_matrix((np.concatenate(mvals), (np.concatenate(mrows), np.concatenate(mcols))), shape=(n, n))
    K.sum_duplicates()
    M.sum_duplicates()

    g = layout.gravity
    f = np.zeros(n)
    for wire, props in (("contact", layout.contact_wire), ("messenger", layout.messenger)):
        dofs = mesh.wire_dofs(wire)
        np.add.at(f, dofs.ravel(), elements.uniform_load_vectors(mesh.element_length, -props.mass_per_length * g).ravel())
    np.add.at(f, ic, -g * m_c)
    np.add.at(f, im, -g * m_m)
    np.add.at(f, sc, -g * layout.steady_arm_mass)
    return M, K, f


def constrain(matrix: sp.spmatrix, constrained: np.ndarray, diagonal: float = 0.0) -> sp.csr_matrix:
    """Zero the rows and columns of ``constrained`` DOFs, with ``diagonal`` on their diagonal."""
    n = matrix.shape[0]
    keep = np.ones(n)
    keep[constrained] = 0.0
    D = sp.diags(keep)
    out = (D @ matrix @ D).tocsr()
    if diagonal != 0.0:
        d = np.zeros(n)
        d[constrained] = diagonal
        out = (out + sp.diags(d)).tocsr()
    out.eliminate_zeros()
    return out
