"""Time-domain solvers of the two-coordinate model.

Between two output instants the model is linear, with a stiffness k_c(v t) that is
periodic in time when the pantograph passes identical spans. The input u is held
constant over each step (zero-order hold). Each step is therefore integrated *exactly* for
a time-invariant system (matrix exponential of the augmented matrix [[A, B], [0, 0]]) and
to fourth order in the step for the moving stiffness (two-point Gauss-Legendre Magnus
integrator, Blanes, Casas & Ros, BIT 40 (2000) 434-450: Omega = dt/2 (X1 + X2) +
sqrt(3)/12 dt^2 [X2, X1]); with periodic coefficients only one period of transition
matrices is computed.

Long records are advanced in blocks (forced block responses computed for all blocks at
once, then a short recursion over block boundaries), so a 100 000-step record costs about
2 sqrt(100 000) vectorised operations instead of 100 000 Python steps.

The unilateral contact law is piecewise linear: contact (Eq. 6 active) and free flight.
The solver advances in the current branch, detects the first sign change of the switching
function (contact force in contact, penetration in flight), locates the switching instant
inside the step by Brent's method on the exact sub-step solution, and restarts in the
other branch from the located state. Excursions shorter than one time step are not
resolved (the switching function is monitored at the output instants).
"""

from __future__ import annotations

import functools
import importlib.util
import math
import os
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from pantodyn.rom.model import N_STATES

_GAUSS = (0.5 - math.sqrt(3.0) / 6.0, 0.5 + math.sqrt(3.0) / 6.0)
_MAX_SWITCHES_PER_STEP = 16


#: Truncation bound of :func:`expm_held_input`: the first neglected Taylor term, relative.
_EXPM_TOLERANCE = 1e-18
#: Norm of the scaled argument at which :func:`expm_held_input` stops halving.
_EXPM_THETA = 0.5


def expm_held_input(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """exp of the augmented [[A, B], [0, 0]] for a stack of small A, vectorised over the stack.

    Returns Phi = exp(A) and Gamma = (sum_k A^(k-1) / k!) B, the blocks of
    exp([[A, B], [0, 0]]) = [[Phi, Gamma], [0, I]] (held-input step). Scaling and squaring
    with a Taylor polynomial: A / 2^s has 1-norm <= 0.5 and the series is cut where
    theta^(d+1) / (d+1)! < 1e-18 (degree 14 at theta = 0.5, a bound on the relative
    truncation error; Moler & Van Loan, SIAM Rev. 45 (2003) 3, "Method 3"); squaring the
    augmented matrix, [[Phi, Gamma], [0, I]]^2 = [[Phi^2, Phi Gamma + Gamma], [0, I]], needs
    only the n x n blocks. One set of matrix products serves the whole stack, where
    :func:`scipy.linalg.expm` loops over it in Python; agreement with scipy is tested.

    Parameters
    ----------
    A : array (..., n, n)
    B : array (..., n, m)

    Returns
    -------
    Phi : array (..., n, n)
    Gamma : array (..., n, m)
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    norm = max(float(np.abs(A).sum(axis=-2).max()) if A.size else 0.0,
               float(np.abs(B).sum(axis=-2).max()) if B.size else 0.0)
    if not math.isfinite(norm):
        raise ValueError("expm_held_input: non-finite matrix entries")
    s = max(0, math.ceil(math.log2(norm / _EXPM_THETA))) if norm > _EXPM_THETA else 0
    theta = norm / 2.0**s
    degree, bound = 1, theta
    while bound * theta / (degree + 1) > _EXPM_TOLERANCE and degree < 40:
        degree += 1
        bound *= theta / degree
    Y = A / 2.0**s
    eye = np.eye(A.shape[-1])
    P = np.broadcast_to(eye, A.shape)    # Horner: P = I + Y/2 (I + Y/3 (... (I + Y/d)))
    for k in range(degree - 1, 0, -1):   # = sum_{k>=1} Y^(k-1) / k!
        P = eye + (Y @ P) / (k + 1)
    Phi = eye + Y @ P
    Gamma = P @ (B / 2.0**s)
    for _ in range(s):
        Gamma = Phi @ Gamma + Gamma
        Phi = Phi @ Phi
    return Phi, Gamma


def magnus_transition(A1, A2, B, dt):
    """Transition (Phi, Gamma) of one held-input step of length dt [s].

    ``A1``, ``A2`` are the state matrices at the two Gauss points of the step (equal for a
    time-invariant system, where the result is the exact exp(A dt) and its input integral),
    ``B`` the input matrix.
    Shapes (..., 4, 4); returns Phi (..., 4, 4) and Gamma (..., 4, 4) with
    z(t + dt) = Phi z(t) + Gamma u.
    """
    dt = np.asarray(dt, dtype=float)[..., None, None]
    # Diagonal similarity scaling (velocities by w = sqrt(max stiffness/mass), inputs to the
    # same magnitude) keeps ||X dt|| near w dt, so expm needs no squaring steps; the result
    # is transformed back exactly.
    w = float(np.sqrt(max(np.abs(A1[..., 2:, :2]).max(), np.abs(A2[..., 2:, :2]).max(), 1e-30)))
    S = np.array([1.0, 1.0, w, w])
    scale_A = S[None, :] / S[:, None]
    Bs = B / S[:, None]
    q = np.ones(B.shape[-1])
    col = np.abs(Bs).max(axis=0)
    usable = col > 1e-150  # a column of denormal-size entries is left unscaled (no overflow)
    q[usable] = w / col[usable]
    # Omega of the augmented X = [[A, B], [0, 0]] in blocks: [X2, X1] = [[A2 A1 - A1 A2, (A2 - A1) B], [0, 0]]
    a1, a2, b = A1 * scale_A, A2 * scale_A, Bs * q
    c = (math.sqrt(3.0) / 12.0) * dt**2
    omega_A = 0.5 * dt * (a1 + a2)
    omega_B = dt * b
    if A1 is not A2 and not np.array_equal(A1, A2):
        omega_A = omega_A + c * (a2 @ a1 - a1 @ a2)
        omega_B = omega_B + c * ((a2 - a1) @ b)
    E_phi, E_gam = expm_held_input(omega_A, omega_B)
    Phi = E_phi / scale_A
    Gamma = E_gam * S[:, None] / q
    return Phi, Gamma


@functools.cache
def _compiled_recursion():
    """The numba kernel of the recursion, or None (numba absent, or
    ``PANTODYN_ROM_BACKEND=numpy``): then the vectorised block recursion below runs."""
    if os.environ.get("PANTODYN_ROM_BACKEND", "auto") == "numpy" or importlib.util.find_spec("numba") is None:
        return None
    try:
        from pantodyn.rom._kernels import recurse
    except Exception:  # a broken numba install: fall back, the numpy path is exact too
        return None
    return recurse


def propagate_linear(Phi: np.ndarray, g: np.ndarray, z0: np.ndarray, phase0: int = 0) -> np.ndarray:
    """States of the recursion z_{k+1} = Phi_{(phase0 + k) mod M} z_k + g_k.

    Parameters
    ----------
    Phi : array (M, n, n)
        Transition matrices of one period of M steps (M = 1: time-invariant).
    g : array (W, n)
        Forced increment of each step (Gamma_k u_k).
    z0 : array (n,)
        State at the start.
    phase0 : int
        Phase (step index modulo M) of the first step.

    Returns
    -------
    array (W + 1, n)
        z_0 ... z_W.
    """
    M, n = Phi.shape[0], Phi.shape[1]
    W = g.shape[0]
    kernel = _compiled_recursion()
    if kernel is not None:
        return kernel(np.ascontiguousarray(Phi, dtype=float), np.ascontiguousarray(g, dtype=float),
                      np.ascontiguousarray(z0, dtype=float), int(phase0 % M))
    Phi = np.roll(Phi, -(phase0 % M), axis=0)
    block = M * math.ceil(math.sqrt(max(W, 1)) / M)
    if block >= W:
        z = np.empty((W + 1, n))
        z[0] = z0
        for k in range(W):
            z[k + 1] = Phi[k % M] @ z[k] + g[k]
        return z
    n_blocks = math.ceil(W / block)
    G = np.zeros((block, n_blocks, n))  # G[j, b] = g[b * block + j]
    full = W // block
    G[:, :full] = g[: full * block].reshape(full, block, n).transpose(1, 0, 2)
    if full < n_blocks:
        G[: W - full * block, full] = g[full * block :]
    Y = np.empty((block + 1, n_blocks, n))  # forced response of every block from rest
    Y[0] = 0.0
    C = np.empty((block + 1, n, n))  # C[j] = Phi_{j-1} ... Phi_0
    C[0] = np.eye(n)
    for j in range(block):
        P = Phi[j % M]
        np.matmul(Y[j], P.T, out=Y[j + 1])
        Y[j + 1] += G[j]
        np.matmul(P, C[j], out=C[j + 1])
    starts = np.empty((n_blocks + 1, n))
    starts[0] = z0
    T = C[block]
    for b in range(n_blocks):
        starts[b + 1] = T @ starts[b] + Y[block, b]
    Z = np.matmul(starts[:n_blocks], C[:block].transpose(0, 2, 1)) + Y[:block]  # (block, n_blocks, n)
    return np.concatenate([Z.transpose(1, 0, 2).reshape(-1, n), starts[-1:]])[: W + 1]


@dataclass(frozen=True)
class SwitchingFunction:
    """s(z, u) = min_i (C_i z + D_i u): positive exactly when the bodies are in contact.

    Continuous and piecewise linear in the state, so a switching instant is a root of s
    along the solution. ``pieces`` is a sequence of (C_i, D_i) row-vector pairs.
    """

    pieces: tuple

    def __call__(self, z, u):
        return np.min([z @ C + u @ D for C, D in self.pieces], axis=0)

    def along(self, coeffs: np.ndarray, u: np.ndarray):
        """Scalar function tau -> s(z(tau), u) for z(tau) = sum_n coeffs[n] tau^n (Horner)."""
        polys = []
        for C, D in self.pieces:
            c = coeffs @ C
            c[0] += u @ D
            polys.append(c[::-1].tolist())

        def value(tau):
            out = math.inf
            for c in polys:
                acc = 0.0
                for a in c:
                    acc = acc * tau + a
                out = min(out, acc)
            return out

        return value


@dataclass
class Branch:
    """One linear branch of the model (contact or free flight) on the time grid."""

    Phi: np.ndarray  # (M, 4, 4) transition matrices of one period
    g: np.ndarray  # (N-1, 4) forced increments Gamma_k u_k
    substep: object  # callable (t, tau, z, u) -> z(t + tau), exact (4th order if time-varying)
    generator: object  # callable (t, h) -> augmented [[A, B], [0, 0]] at the middle of [t, t + h]
    time_invariant: bool = True


class _Branches:
    """{True: contact, False: free} with the free branch built on first use."""

    def __init__(self, contact: Branch, free):
        self._items = {True: contact, False: free}

    def __getitem__(self, mode: bool) -> Branch:
        item = self._items[mode]
        if not isinstance(item, Branch):
            item = self._items[mode] = item()
        return item


@dataclass
class PiecewiseSolution:
    """States on the grid, branch at each grid instant and the located switching instants."""

    z: np.ndarray
    in_contact: np.ndarray
    separation_times: list = field(default_factory=list)
    recontact_times: list = field(default_factory=list)


def solve_piecewise(
    contact: Branch,
    free: Branch | None,
    switching,
    u: np.ndarray,
    time: np.ndarray,
    z0: np.ndarray,
    in_contact0: bool,
) -> PiecewiseSolution:
    """Advance the model on the grid ``time``; ``free=None`` means bilateral (one branch).

    ``free`` may also be a zero-argument callable returning the free-flight branch: it is
    then built only if the contact is ever lost (its period of transition matrices costs as
    much as the contact branch's).

    Starts from state ``z0`` in the contact branch if ``in_contact0``; ``u`` holds the input
    of each step, ``time`` the output grid.
    ``switching(z, u)`` (vectorised over leading axes) is positive exactly when the bodies
    are in contact; it must be continuous in z so that the switching instant is a root.
    """
    N = time.size
    dt = time[1] - time[0]
    if free is None:
        return PiecewiseSolution(z=propagate_linear(contact.Phi, contact.g, z0), in_contact=np.ones(N, dtype=bool))
    z = np.empty((N, N_STATES))
    z[0] = z0
    state = np.zeros(N, dtype=bool)
    sol = PiecewiseSolution(z=z, in_contact=state)

    branches = _Branches(contact, free)

    def crossed(mode: bool, s):
        return s <= 0.0 if mode else s > 0.0

    mode = in_contact0
    k, window = 0, 32
    while k < N - 1:
        br = branches[mode]
        if crossed(mode, switching(z[k], u[k])):  # switch at a grid instant
            (sol.separation_times if mode else sol.recontact_times).append(time[k])
            mode = not mode
            br = branches[mode]
        state[k] = mode
        W = min(window, N - 1 - k)
        M = br.Phi.shape[0]
        zz = propagate_linear(br.Phi, br.g[k : k + W], z[k], phase0=k % M)
        s_end = switching(zz[1:], u[k : k + W])  # end of step j, input u_j
        s_next = switching(zz[1:W], u[k + 1 : k + W])  # start of step j+1, input u_{j+1}
        hit_end = np.flatnonzero(crossed(mode, s_end))
        hit_next = np.flatnonzero(crossed(mode, s_next))
        i_end = hit_end[0] if hit_end.size else W
        i_next = hit_next[0] + 1 if hit_next.size else W  # grid offset of a start-of-step switch
        if i_end >= W and i_next >= W:
            z[k + 1 : k + W + 1] = zz[1:]
            state[k + 1 : k + W + 1] = mode
            k += W
            window = min(2 * window, 16384)
            continue
        if i_next <= i_end:  # input jump at a grid instant triggers the switch there
            z[k + 1 : k + i_next + 1] = zz[1 : i_next + 1]
            state[k + 1 : k + i_next + 1] = mode
            k += i_next
            window = 32
            continue
        j = k + i_end  # the switch happens inside step j
        z[k + 1 : j + 1] = zz[1 : i_end + 1]
        state[k + 1 : j + 1] = mode
        z[j + 1], mode = _resolve_step(branches, switching, mode, time[j], dt, z[j], u[j], sol)
        state[j + 1] = mode
        k = j + 1
        window = 32
    state[-1] = mode if N > 1 else in_contact0
    return sol


def _taylor_coefficients(X: np.ndarray, z: np.ndarray, u: np.ndarray, h: float) -> np.ndarray:
    """Coefficients c_n = (X^n [z; u] / n!)[:4] of the held-input solution z(tau) = sum c_n tau^n.

    With X frozen over the step this is the exact exponential, truncated where the bound
    (w h)^n / n! on the relative size of the next term (w: largest modal rate) drops below
    1e-17 for every tau <= h.
    """
    w_rate = float(np.sqrt(max(np.abs(X[2:N_STATES, :2]).max(), 1e-30)))
    scale = max(w_rate * h, 1e-3)
    w = np.concatenate([z, u])
    terms, bound, n = [w], 1.0, 1
    while n < 4 or bound > 1e-17:
        w = X @ w / n
        terms.append(w)
        bound *= scale / n
        n += 1
        if n > 60:
            break
    return np.array(terms)[:, :N_STATES]


def _polynomial(coeffs: np.ndarray):
    powers = np.arange(coeffs.shape[0])
    return lambda tau: (tau**powers) @ coeffs


def _past_the_root(s_of, tau, upper, step, entering):
    """Smallest tau' >= tau (<= upper) on the new branch's side of the switching surface.

    A root from Brent's method lies within ``step`` of the true root but on either side;
    starting the new branch on the wrong side by round-off would switch straight back.
    """
    for _ in range(60):
        value = s_of(tau)
        if (value > 0.0) == entering or tau >= upper:
            return tau
        tau = min(tau + step, upper)
        step *= 2.0
    return upper


def _resolve_step(branches, switching, mode, t0, dt, z_start, u_k, sol):
    """Integrate one step containing switching instants; return end state and branch.

    The switching instant is first found on the Taylor polynomial of the step's exact
    solution (cheap), then, for a time-varying branch, refined on the fourth-order Magnus
    sub-step within a narrow bracket.
    """
    t, z_cur, remaining = t0, z_start, dt
    xtol = 1e-13 * dt
    for _ in range(_MAX_SWITCHES_PER_STEP):
        br = branches[mode]
        coeffs = _taylor_coefficients(br.generator(t, remaining), z_cur, u_k, remaining)
        poly = _polynomial(coeffs)
        # time-invariant: the polynomial is the exact solution; else the Magnus sub-step
        exact = poly if br.time_invariant else (lambda tau: br.substep(t, tau, z_cur, u_k))

        def s_exact(tau):
            return float(switching(exact(tau), u_k))

        z_end = exact(remaining)
        s_end = float(switching(z_end, u_k))
        if not (s_end <= 0.0 if mode else s_end > 0.0):
            return z_end, mode
        s0 = float(switching(z_cur, u_k))
        if not mode and s0 > 0:  # round-off at a switch: already in contact
            tau = 0.0
        else:
            s_poly = switching.along(coeffs, u_k)
            if s_poly(remaining) * s0 <= 0:
                tau = optimize.brentq(s_poly, 0.0, remaining, xtol=xtol)
            else:
                tau = optimize.brentq(s_exact, 0.0, remaining, xtol=xtol)
            if not br.time_invariant:
                h = 1e-3 * remaining
                lo, hi = max(tau - h, 0.0), min(tau + h, remaining)
                f_lo, f_hi = s_exact(lo) if lo > 0 else s0, s_exact(hi) if hi < remaining else s_end
                bracket = (lo, hi) if f_lo * f_hi <= 0 else (0.0, remaining)
                tau = optimize.brentq(s_exact, *bracket, xtol=xtol)
            tau = _past_the_root(s_exact, tau, remaining, xtol, entering=not mode)
        z_cur = exact(tau)
        (sol.separation_times if mode else sol.recontact_times).append(t + tau)
        t, remaining, mode = t + tau, remaining - tau, not mode
        if remaining <= 1e-12 * dt:
            return z_cur, mode
    raise RuntimeError(
        f"contact chatters: more than {_MAX_SWITCHES_PER_STEP} switches within the step at t = {t0:.6g} s; "
        "reduce time_step or add contact damping"
    )
