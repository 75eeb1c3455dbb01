"""Generalised-alpha time integration with a once-factorised banded effective matrix.

Scheme: generalised-alpha of Chung & Hulbert (J. Appl. Mech. 60, 1993, 371-375,
doi:10.1115/1.2900803), second-order accurate and unconditionally stable for linear systems,
with a user-set high-frequency spectral radius rho_inf:

    alpha_m = (2 rho_inf - 1) / (rho_inf + 1),   alpha_f = rho_inf / (rho_inf + 1),
    gamma = 1/2 - alpha_m + alpha_f,             beta = (1 - alpha_m + alpha_f)^2 / 4,

    M a_{n+1-alpha_m} + C v_{n+1-alpha_f} + K u_{n+1-alpha_f} = f_{n+1-alpha_f},

with Newmark updates u_{n+1} = u_n + dt v_n + dt^2 ((1/2 - beta) a_n + beta a_{n+1}),
v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1}). Solving for a_{n+1} needs the constant
effective matrix

    S = (1 - alpha_m) M + (1 - alpha_f) gamma dt C + (1 - alpha_f) beta dt^2 K,

factorised once (banded Cholesky, LAPACK dpbtrf; each solve dpbtrs costs O(n kd)).

Nonlinear forces (moving penalty contact, slack droppers) act on a handful of DOFs. Their
effect is S^{-1} g for a few sparse vectors g. Because S is dominated by the mass term at
structural time steps, its inverse decays exponentially away from the diagonal (decay length
about c dt sqrt(beta) plus the consistent-mass coupling, i.e. a few elements); :class:`LocalInverse`
stores, for every station, the columns of S^{-1} for its contact-wire w, theta and messenger w
DOFs truncated to the window where they exceed ``tolerance`` times their peak (1e-13 by
default, i.e. exact to rounding). Memory is n_stations x 3 x window, linear in the DOFs, and
the per-step correction costs O(window), independent of the line length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lapack

from pantodyn.errors import ParameterError


@dataclass(frozen=True)
class GeneralizedAlpha:
    """Generalised-alpha coefficients for time step ``dt`` [s] and spectral radius ``rho_inf`` [-]."""

    dt: float
    rho_inf: float

    @property
    def alpha_m(self) -> float:
        """alpha_m [-]."""
        return (2.0 * self.rho_inf - 1.0) / (self.rho_inf + 1.0)

    @property
    def alpha_f(self) -> float:
        """alpha_f [-]."""
        return self.rho_inf / (self.rho_inf + 1.0)

    @property
    def gamma(self) -> float:
        """gamma [-]."""
        return 0.5 - self.alpha_m + self.alpha_f

    @property
    def beta(self) -> float:
        """beta [-]."""
        return 0.25 * (1.0 - self.alpha_m + self.alpha_f) ** 2

    def effective_coefficients(self) -> tuple[float, float, float]:
        """(c_M, c_C, c_K) with S = c_M M + c_C C + c_K K."""
        dt, af = self.dt, self.alpha_f
        return 1.0 - self.alpha_m, (1.0 - af) * self.gamma * dt, (1.0 - af) * self.beta * dt * dt


class BandedSPD:
    """Banded Cholesky factorisation of a sparse symmetric positive definite matrix.

    Parameters
    ----------
    matrix : scipy.sparse matrix, shape (n, n)
        Symmetric positive definite, banded (half-bandwidth ``kd`` found from the pattern).
    """

    def __init__(self, matrix: sp.spmatrix):
        coo = sp.triu(matrix, format="coo")
        self.n = matrix.shape[0]
        self.kd = int((coo.col - coo.row).max()) if coo.nnz else 0
        ab = np.zeros((self.kd + 1, self.n))
        ab[self.kd + coo.row - coo.col, coo.col] = coo.data
        factor, info = lapack.dpbtrf(ab)
        if info != 0:
            raise ParameterError(
                f"effective matrix not positive definite (LAPACK dpbtrf info = {info}); check stiffness and mass inputs"
            )
        self.factor = factor

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Solve S x = rhs (rhs of shape (n,) or (n, k))."""
        x, info = lapack.dpbtrs(self.factor, rhs)
        return x


class LocalInverse:
    """Columns of S^{-1} for chosen DOF kinds, truncated to a window of stations (module docstring).

    Parameters
    ----------
    solver : BandedSPD
        Factorised S.
    n_stations : int
        Number of stations; DOF = dofs_per_station * station + kind.
    kinds : sequence of int
        DOF kinds (offsets inside a station) whose columns are stored.
    dofs_per_station : int
        DOFs per station.
    tolerance : float
        Relative truncation threshold [-].
    zero_dofs : array of int
        DOFs whose rows and columns are forced to zero (anchored DOFs: a force there goes to
        the anchor, and nothing moves them).
    """

    def __init__(self, solver: BandedSPD, n_stations: int, kinds, dofs_per_station: int = 4,
                 tolerance: float = 1e-13, zero_dofs=()):
        self.dps = dofs_per_station
        self.n_stations = n_stations
        self.kinds = tuple(kinds)
        self.kind_index = {k: i for i, k in enumerate(self.kinds)}
        n = solver.n
        zero = np.zeros(n, dtype=bool)
        zero[np.asarray(zero_dofs, dtype=int)] = True
        self.radius = self._radius(solver, tolerance, zero)
        W = self.radius
        P = min(2 * W + 1, n_stations)
        L = self.dps * (2 * W + 1)
        self.length = L
        Z = np.zeros((len(self.kinds), n_stations, L))
        pad = self.dps * W
        span = np.arange(L)
        for ki, kind in enumerate(self.kinds):
            for offset in range(P):
                stations = np.arange(offset, n_stations, P)
                rhs = np.zeros(n)
                rhs[self.dps * stations + kind] = 1.0
                rhs[zero] = 0.0
                z = solver.solve(rhs)
                z[zero] = 0.0
                zp = np.concatenate([np.zeros(pad), z, np.zeros(pad + self.dps)])
                Z[ki, stations] = zp[(self.dps * stations)[:, None] + span[None, :]]
            dofs = self.dps * np.arange(n_stations) + kind
            Z[ki, zero[dofs]] = 0.0
        self.Z = Z

    def _radius(self, solver: BandedSPD, tolerance: float, zero: np.ndarray) -> int:
        n, ns = solver.n, self.n_stations
        radius = 0
        for s in {ns // 2, max(ns // 2 - 3, 0), min(ns // 2 + 5, ns - 1)}:
            for kind in self.kinds:
                rhs = np.zeros(n)
                rhs[self.dps * s + kind] = 1.0
                rhs[zero] = 0.0
                z = np.abs(solver.solve(rhs)).reshape(ns, self.dps).max(axis=1)
                if z.max() == 0:
                    continue
                big = np.flatnonzero(z > tolerance * z.max())
                radius = max(radius, int(np.abs(big - s).max()))
        return min(radius + 1, ns)

    def start(self, station: int) -> int:
        """First DOF covered by the window of ``station`` (may be negative)."""
        return self.dps * (station - self.radius)

    def column(self, dof: int) -> tuple[int, np.ndarray]:
        """(start DOF, values) of the truncated column S^{-1} e_dof."""
        s, kind = divmod(dof, self.dps)
        return self.start(s), self.Z[self.kind_index[kind], s]

    def entries(self, rows, cols) -> np.ndarray:
        """S^{-1}[rows, cols] (element-wise, arrays of equal shape); 0 outside the windows."""
        rows = np.asarray(rows, dtype=int)
        cols = np.asarray(cols, dtype=int)
        s, kind = np.divmod(cols, self.dps)
        ki = np.vectorize(self.kind_index.__getitem__, otypes=[int])(kind) if kind.size else kind
        off = rows - self.dps * (s - self.radius)
        ok = (off >= 0) & (off < self.length)
        out = np.zeros(rows.shape)
        out[ok] = self.Z[ki[ok], s[ok], off[ok]]
        return out

    def add_column(self, target: np.ndarray, dof: int, weight: float) -> None:
        """target += weight * S^{-1} e_dof (truncated), clipped to the array."""
        s, kind = divmod(dof, self.dps)
        lo = self.dps * (s - self.radius)
        z = self.Z[self.kind_index[kind], s]
        a, b = max(lo, 0), min(lo + self.length, target.size)
        target[a:b] += weight * z[a - lo : b - lo]


def integrate_linear(mass, stiffness, damping, time_step: float, n_steps: int, *, rho_inf: float = 0.8,
                     displacement0=None, velocity0=None, force=None, constrained=()):
    """Generalised-alpha integration of a linear system M u'' + C u' + K u = f(t).

    The same scheme and coefficients as the catenary time loop; used for closed-form checks
    (wave speed, order of accuracy) on single wires.

    Parameters
    ----------
    mass, stiffness, damping : scipy.sparse matrices, shape (n, n)
        M [kg], K [N/m], C [N s/m] (symmetric, banded).
    time_step : float
        dt [s].
    n_steps : int
        Number of steps.
    rho_inf : float
        Spectral radius at infinite frequency [-].
    displacement0, velocity0 : arrays, shape (n,), optional
        Initial state [m, m/s] (default zero).
    force : callable, optional
        t [s] -> f(t), shape (n,) [N].
    constrained : array of int
        DOFs held at zero.

    Returns
    -------
    time : array, shape (n_steps + 1,)
    displacement : array, shape (n_steps + 1, n)
    """
    from pantodyn.catenary.assembly import constrain

    ga = GeneralizedAlpha(time_step, rho_inf)
    cm, cc, ck = ga.effective_coefficients()
    constrained = np.asarray(constrained, dtype=int)
    M = constrain(sp.csr_matrix(mass), constrained)
    K = constrain(sp.csr_matrix(stiffness), constrained)
    C = constrain(sp.csr_matrix(damping), constrained)
    S = constrain(cm * M + cc * C + ck * K, constrained, diagonal=1.0)
    solver = BandedSPD(S)
    n = M.shape[0]
    u = np.zeros(n) if displacement0 is None else np.array(displacement0, dtype=float)
    v = np.zeros(n) if velocity0 is None else np.array(velocity0, dtype=float)
    u[constrained] = 0.0
    v[constrained] = 0.0
    f = (lambda t: np.zeros(n)) if force is None else force

    def load(t):
        out = np.array(f(t), dtype=float)
        out[constrained] = 0.0
        return out

    # consistent initial acceleration: M a0 = f(0) - C v0 - K u0
    Mi = constrain(M, constrained, diagonal=1.0)
    a = BandedSPD(Mi).solve(load(0.0) - C @ v - K @ u)
    dt, am, af, beta, gamma = time_step, ga.alpha_m, ga.alpha_f, ga.beta, ga.gamma
    out = np.empty((n_steps + 1, n))
    out[0] = u
    for i in range(n_steps):
        t_mid = (i + 1 - af) * dt
        uh = u + dt * v + dt * dt * (0.5 - beta) * a
        vh = v + dt * (1.0 - gamma) * a
        rhs = load(t_mid) - am * (M @ a) - C @ ((1 - af) * vh + af * v) - K @ ((1 - af) * uh + af * u)
        a_new = solver.solve(rhs)
        u = uh + beta * dt * dt * a_new
        v = vh + gamma * dt * a_new
        a = a_new
        out[i + 1] = u
    return time_step * np.arange(n_steps + 1), out
