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
