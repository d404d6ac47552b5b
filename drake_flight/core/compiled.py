"""Compiled kernels: ``kernel`` is numba's ``njit`` with an on-disk cache.

Each controller keeps its readable law (plain numpy / floats) and runs a compiled
transcription of it once per tick; tests check the two agree to 1e-10 on random states.
Kernels compile on their first call (a few seconds per paper, once per machine): the
machine code is cached under ``$NUMBA_CACHE_DIR`` if the user set it, else under the
user's cache directory (``$XDG_CACHE_HOME`` or ``~/.cache``)``/drake_flight/numba``, so a
read-only install (site-packages) still keeps its cache and later runs start at once.
No C/C++ compiler is needed: numba and llvmlite come as wheels.
"""

import os
from pathlib import Path

import numpy as np


def cache_dir():
    """Where compiled kernels are cached (see the module docstring)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "drake_flight" / "numba"


os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_dir()))

import numba  # noqa: E402  (after NUMBA_CACHE_DIR is set)


def kernel(fn):
    """``fn`` compiled (no Python objects inside, no fast-math: IEEE results, so the
    compiled path matches its numpy reference to rounding), cached on disk."""
    return numba.njit(cache=True, nogil=True)(fn)


def readonly(array):
    """A read-only copy of ``array``: what Drake's ``get_value()`` hands a callback, for
    warming a kernel up with the very argument types it will see in a simulation (numba
    compiles one specialisation per type, read-only arrays included)."""
    out = np.array(array, float)
    out.flags.writeable = False
    return out


@kernel
def skew(v):
    """S(v) (3 x 3) with S(v) w = v x w: ``core.quaternion.skew`` for kernels."""
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2], S[1, 2] = -v[2], v[1], -v[0]
    S[1, 0], S[2, 0], S[2, 1] = v[2], -v[1], v[0]
    return S


@kernel
def cholesky(A):
    """L (lower) with L L^T = A for a symmetric positive definite A, in plain loops (for
    the small systems of a tick several times faster than numba's LAPACK call with its
    copies and checks). A not positive definite: ValueError."""
    n = A.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            raise ValueError("cholesky: the matrix is not positive definite")
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return L


@kernel
def cholesky_solve_many(L, B):
    """X with L L^T X = B (B: n x m), L from ``cholesky``: the substitutions row by row
    over all m columns at once (contiguous rows: the inner loops vectorise)."""
    X = np.ascontiguousarray(B).copy()
    n, m = X.shape
    for i in range(n):  # L Y = B
        for k in range(i):
            l = L[i, k]
            for c in range(m):
                X[i, c] -= l * X[k, c]
        d = 1.0 / L[i, i]
        for c in range(m):
            X[i, c] *= d
    for i in range(n - 1, -1, -1):  # L^T X = Y
        for k in range(i + 1, n):
            l = L[k, i]
            for c in range(m):
                X[i, c] -= l * X[k, c]
        d = 1.0 / L[i, i]
        for c in range(m):
            X[i, c] *= d
    return X


@kernel
def cholesky_solve(L, b):
    """x with L L^T x = b (b: a vector), L from ``cholesky`` (``cholesky_solve_many``
    on one column)."""
    return cholesky_solve_many(L, np.ascontiguousarray(b).reshape(len(b), 1)).reshape(len(b))


@kernel
def spd_solve(A, b):
    """x with A x = b, A symmetric positive definite, b a vector (``cholesky``)."""
    return cholesky_solve(cholesky(A), b)
