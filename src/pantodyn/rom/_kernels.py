"""Compiled (numba) kernel of the ROM's linear recursion; imported only when numba exists.

The same arithmetic as the sequential branch of
:func:`pantodyn.rom.time_domain.propagate_linear`, without the Python loop.
"""

import numba
import numpy as np


@numba.njit(cache=True)
def recurse(Phi, g, z0, phase0):  # pragma: no cover - compiled
    """z_{k+1} = Phi_{(phase0 + k) mod M} z_k + g_k for k = 0 .. W-1; returns z_0 .. z_W."""
    W = g.shape[0]
    n = z0.shape[0]
    M = Phi.shape[0]
    z = np.empty((W + 1, n))
    z[0] = z0
    for k in range(W):
        P = Phi[(phase0 + k) % M]
        for i in range(n):
            acc = g[k, i]
            for j in range(n):
                acc += P[i, j] * z[k, j]
            z[k + 1, i] = acc
    return z
