"""Compiled kernels: the ``kernel`` decorator, kernel layouts, and the small maths every
paper's kernels share (3-vectors, quaternions, Cholesky).

Each controller keeps its readable law (plain numpy) and runs a compiled transcription of
it once per tick; tests check the two agree to 1e-10 on random states. ``kernel`` is
numba's ``njit`` with an on-disk cache: kernels compile on their first call (a few seconds
per paper, once per machine) and the machine code is cached under ``$NUMBA_CACHE_DIR`` if
the user set it, else under the user's cache directory (``$XDG_CACHE_HOME`` or
``~/.cache``)``/drake_flight/numba/<digest of the kernel sources>``, so a read-only
install (site-packages) still keeps its cache, later runs start at once, and a changed
kernel file never meets machine code compiled from its old version. No C/C++ compiler is
needed: numba and llvmlite come as wheels.

A kernel's arguments and results are grouped and named by a ``KernelLayout``: a table of
(name, shape, dtype) declared once beside the kernel, packed into a numpy structured
array (a record to numba: fields by name, passed as cheaply as one array, where a named
tuple costs microseconds per call); a call site packs a group once (per law, per tick)
and reads results by name.

The 3-vector and quaternion helpers take and return tuples of floats (kept on the stack:
no allocation per tick) and accept arrays as well; quaternions are (w, x, y, z) with
Hamilton's product, as ``core.quaternion`` (their numpy forms).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np


def kernel_sources_tag() -> str:
    """A digest of every source file of the package that defines kernels. numba checks a
    cached kernel against its own file only, not against the kernels it calls (and
    compiles into itself) from other files, so the cache is kept per tag: a change to any
    kernel file starts a fresh one instead of loading stale machine code."""
    import hashlib

    digest = hashlib.sha256()
    for path in kernel_source_files():
        digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()[:16]


def kernel_source_files() -> list[Path]:
    """The package's source files that define kernels (with ``@kernel``)."""
    package = Path(__file__).resolve().parents[1]
    return [path for path in sorted(package.rglob("*.py")) if b"@kernel" in path.read_bytes()]


def cache_dir() -> Path:
    """Where compiled kernels are cached (see the module docstring)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "drake_flight" / "numba" / kernel_sources_tag()


os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_dir()))

import numba  # noqa: E402  (after NUMBA_CACHE_DIR is set)

#: A 3-vector as the helpers below take it: a tuple of floats or an array.
Vec3: TypeAlias = tuple[float, float, float] | np.ndarray
#: A quaternion (w, x, y, z) as a tuple of floats or an array.
Quat: TypeAlias = tuple[float, float, float, float] | np.ndarray


#: Every kernel defined so far, by the package that defines it (``announce_compiling``).
KERNELS: dict[str, list[str]] = {}
_ANNOUNCED: set[str] = set()


def kernel(fn: Callable) -> Any:
    """``fn`` compiled (no Python objects inside, no fast-math: IEEE results, so the
    compiled path matches its numpy reference to rounding), cached on disk."""
    package = fn.__module__.split(".")[1] if fn.__module__.count(".") >= 1 else fn.__module__
    KERNELS.setdefault(package, []).append(fn.__name__)
    return numba.njit(cache=True, nogil=True)(fn)


def cached_kernel_names() -> set[str]:
    """The names of the kernels with machine code in the on-disk cache (for some
    argument types): numba's index files are ``<module>.<function>-<line>.nbi``."""
    return {path.name.split(".", 1)[1].rsplit("-", 1)[0] for path in cache_dir().rglob("*.nbi")}


def uncompiled_kernels(package: str) -> list[str]:
    """The kernels of ``package`` (``multirotor``, ``core``, ...) with no machine code in
    the on-disk cache yet (their first call compiles them)."""
    cached = cached_kernel_names()
    return [name for name in KERNELS.get(package, []) if name not in cached]


def announce_compiling(packages: Iterable[str] = ()) -> None:
    """Say once per process (the ``drake_flight`` logger, at WARNING: on stderr unless
    silenced, as ``--quiet`` does) when kernels of ``packages`` (a paper's: its entry
    kernels, which compile the shared helpers they call into themselves; default every
    package imported so far) are about to be compiled for this machine, which happens
    once and takes a while."""
    import logging

    for package in list(packages) or list(KERNELS):
        if package in _ANNOUNCED:
            continue
        _ANNOUNCED.add(package)
        missing = uncompiled_kernels(package)
        if missing:
            logging.getLogger("drake_flight").warning(
                "drake-flight: compiling %d %s kernels for this machine (once: later runs load "
                "them from %s; up to a minute or more on 2 cores)",
                len(missing),
                package,
                cache_dir(),
            )


def argument_types(*args: Any) -> tuple:
    """The numba signature of a call with ``args`` (what the call would compile)."""
    return tuple(numba.typeof(a) for a in args)


class CompileBeside:
    """Kernels for given signatures (``there``: a list of (kernel, ``argument_types(...)``))
    compiling, those not yet in the on-disk cache, in a forked child (into the cache,
    ignoring Ctrl-C) while this process goes on, on a machine with a second core;
    ``join()`` waits for the child and loads them (compiles them here without a child)."""

    def __init__(self, there: list) -> None:
        import signal

        from drake_flight.core.background import second_core

        self.there, self.child = there, 0
        cached = cached_kernel_names() if there else set()  # (a walk of the cache folder)
        pending = [(k, sig) for k, sig in there if k.py_func.__name__ not in cached]
        if pending and second_core():
            self.child = os.fork()
            if self.child == 0:  # compile into the cache, leave without the exit hooks
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                try:
                    for k, sig in pending:
                        k.compile(sig)
                finally:
                    os._exit(0)

    def join(self) -> None:
        """Wait for the child, then load (or compile) every kernel of ``there``."""
        if self.child:
            os.waitpid(self.child, 0)
            self.child = 0
        for k, sig in self.there:
            k.compile(sig)

    def cancel(self) -> None:
        """Stop the child, if any (Ctrl-C or an error while this process went on)."""
        import signal

        if self.child:
            os.kill(self.child, signal.SIGKILL)
            os.waitpid(self.child, 0)
            self.child = 0


def compile_side_by_side(here: list, there: list) -> None:
    """Compile kernels for given signatures without running them: those of ``there``
    beside this process (``CompileBeside``) while it compiles ``here`` (same form); a
    first run's compile time is then the longer list's, not the sum."""
    beside = CompileBeside(there)
    try:
        for k, sig in here:
            k.compile(sig)
    except BaseException:  # Ctrl-C or an error: no child left behind
        beside.cancel()
        raise
    beside.join()


def readonly(array: Any) -> np.ndarray:
    """A read-only copy of ``array``: what Drake's ``get_value()`` hands a callback, for
    warming a kernel up with the very argument types it will see in a simulation (numba
    compiles one specialisation per type, read-only arrays included)."""
    out = np.array(array, float)
    out.flags.writeable = False
    return out


class KernelLayout:
    """A named group of a kernel's arguments or results, declared once.

    ``fields``: (name, shape) or (name, shape, dtype) per entry; a shape is () for a
    scalar or a tuple whose entries are sizes or dimension names (``"n"``, ``"k"``) bound
    when packing; dtype ``float`` (default), ``int`` or ``bool``. A packed group is a
    one-element numpy structured array: a kernel reads ``group[0].name`` (numba types it
    as a record, passed as fast as one array), Python reads ``group["name"][0]``."""

    def __init__(self, name: str, fields: Iterable[tuple]) -> None:
        self.name = name
        self.fields = tuple((f[0], tuple(f[1]), f[2] if len(f) > 2 else float) for f in fields)
        self._dtypes: dict = {}
        self._slices: dict = {}

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f[0] for f in self.fields)

    def _shape(self, shape, dims):
        try:
            return tuple(dims[s] if isinstance(s, str) else s for s in shape)
        except KeyError as e:
            raise ValueError(f"{self.name}: dimension {e} not given") from None

    def dtype(self, dims: dict | None = None) -> np.dtype:
        """The structured dtype of the group for the dimensions ``dims`` (made once per
        set of dimensions: a tick's buffers are allocated with it)."""
        key = tuple(sorted((dims or {}).items()))
        cached = self._dtypes.get(key)
        if cached is None:
            fields = [
                (name, dtype, self._shape(shape, dims or {})) for name, shape, dtype in self.fields
            ]
            cached = self._dtypes[key] = np.dtype(fields)
        return cached

    def pack(self, dims: dict | None = None, **values: Any) -> np.ndarray:
        """The group holding ``values`` (every field, no other), each checked against its
        declared shape (``dims`` binds the dimension names) and converted once."""
        missing = set(self.names) - set(values)
        extra = set(values) - set(self.names)
        if missing or extra:
            raise ValueError(f"{self.name}: missing {sorted(missing)}, unknown {sorted(extra)}")
        group = np.zeros(1, self.dtype(dims))
        for name, shape, dtype in self.fields:
            value = np.asarray(values[name], dtype=dtype)
            expected = self._shape(shape, dims or {})
            if value.shape != expected:
                raise ValueError(
                    f"{self.name}.{name}: shape {expected} expected, got {value.shape}"
                )
            group[name][0] = value
        return group

    def zeros(self, dims: dict | None = None) -> np.ndarray:
        """The group with every field zero (buffers a kernel writes into)."""
        return np.zeros(1, self.dtype(dims))

    def slices(self, dims: dict | None = None) -> dict[str, slice]:
        """{name: slice} of the fields laid end to end in one flat vector (the layout of
        a state group holding them; worked out once per set of dimensions, as ``dtype``:
        a tick may ask for it)."""
        key = tuple(sorted((dims or {}).items()))
        cached = self._slices.get(key)
        if cached is None:
            cached, start = {}, 0
            for name, shape, _ in self.fields:
                size = int(np.prod(self._shape(shape, dims or {}), dtype=int))
                cached[name], start = slice(start, start + size), start + size
            self._slices[key] = cached
        return dict(cached)

    def size(self, dims: dict | None = None) -> int:
        """The flat vector's size (``slices``)."""
        return sum(s.stop - s.start for s in self.slices(dims).values())


# -- 3-vectors and quaternions (tuples; arrays accepted) ---------------------------------
@kernel
def vec3(a: np.ndarray, i: int = 0) -> Vec3:
    """The 3-vector a[i:i + 3] as a tuple."""
    return (a[i], a[i + 1], a[i + 2])


@kernel
def add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@kernel
def sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@kernel
def scale(s: float, a: Vec3) -> Vec3:
    return (s * a[0], s * a[1], s * a[2])


@kernel
def dot(a: Vec3, b: Vec3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@kernel
def cross(a: Vec3, b: Vec3) -> Vec3:
    """a x b (``numpy.cross``)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@kernel
def qmul(a: Quat, b: Quat) -> Quat:
    """Hamilton's product a o b (``core.quaternion.quat_mul``)."""
    return (
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    )


@kernel
def qconj(q: Quat) -> Quat:
    """The conjugate (the inverse of a unit quaternion, ``core.quaternion.quat_inv``)."""
    return (q[0], -q[1], -q[2], -q[3])


@kernel
def rotate(q: Quat, v: Vec3) -> Vec3:
    """R(q) v for a unit quaternion q: v + w t + e x t with t = 2 e x v."""
    e = (q[1], q[2], q[3])
    t = scale(2.0, cross(e, v))
    return add(add(v, scale(q[0], t)), cross(e, t))


@kernel
def matvec3(J: np.ndarray, v: Vec3) -> Vec3:
    """J v for a row-major 3x3 matrix stored flat in J[0:9]."""
    return (
        J[0] * v[0] + J[1] * v[1] + J[2] * v[2],
        J[3] * v[0] + J[4] * v[1] + J[5] * v[2],
        J[6] * v[0] + J[7] * v[1] + J[8] * v[2],
    )


@kernel
def rotation_matrix(q: Quat) -> np.ndarray:
    """R(q) (3 x 3 array) of a not necessarily unit quaternion (``core.quaternion.
    rotation``)."""
    n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    R[1, 0], R[1, 1], R[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    R[2, 0], R[2, 1], R[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    return R


@kernel
def quaternion_of_rotation(R: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (3 x 3 array; the
    inverse of ``rotation_matrix``; Shepperd's method: the largest of 1 + trace and
    1 + 2 R_ii - trace under the root)."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    q = np.empty(4)
    if t >= R[0, 0] and t >= R[1, 1] and t >= R[2, 2]:
        r = np.sqrt(1.0 + t)
        q[0], s = 0.5 * r, 0.5 / r
        q[1], q[2], q[3] = (R[2, 1] - R[1, 2]) * s, (R[0, 2] - R[2, 0]) * s, (R[1, 0] - R[0, 1]) * s
    else:
        i = 0
        if R[1, 1] > R[i, i]:
            i = 1
        if R[2, 2] > R[i, i]:
            i = 2
        j, k = (i + 1) % 3, (i + 2) % 3
        r = np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        s = 0.5 / r
        q[1 + i], q[0] = 0.5 * r, (R[k, j] - R[j, k]) * s
        q[1 + j], q[1 + k] = (R[j, i] + R[i, j]) * s, (R[k, i] + R[i, k]) * s
    if q[0] < 0:
        q *= -1.0
    return q


@kernel
def skew(v: Vec3) -> np.ndarray:
    """S(v) (3 x 3 array) with S(v) w = v x w (``core.quaternion.skew``)."""
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2], S[1, 2] = -v[2], v[1], -v[0]
    S[1, 0], S[2, 0], S[2, 1] = v[2], -v[1], v[0]
    return S


# -- writing into parts of arrays, in loops ------------------------------------------------
# (numba compiles a slice assignment, ``a[i:j] = b``, with an error message that formats
# the shapes: some 4 s of string code in a first run; these loops need none)
@kernel
def put(dst: np.ndarray, start: int, src: np.ndarray, sign: float = 0.0) -> None:
    """dst[start:start + len(src)] = src, or with ``sign`` +-1: += sign * src (1-D)."""
    for i in range(len(src)):
        if sign == 0.0:
            dst[start + i] = src[i]
        else:
            dst[start + i] += sign * src[i]


@kernel
def put_block(dst: np.ndarray, row: int, col: int, src: np.ndarray, sign: float = 0.0) -> None:
    """dst[row:, col:] (src's shape) = src, or with ``sign`` +-1: += sign * src (2-D)."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            if sign == 0.0:
                dst[row + i, col + j] = src[i, j]
            else:
                dst[row + i, col + j] += sign * src[i, j]


# -- products, in loops -------------------------------------------------------------------
# (numba's ``@`` calls BLAS through wrappers it compiles anew for each layout of its
# operands, about 0.5 s apiece in a first run; for a tick's small matrices these loops are
# as fast)
@kernel
def matmul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A @ B for 2-D A and B, a new C-ordered array (ValueError when the shapes do not
    match)."""
    n, inner, m = A.shape[0], A.shape[1], B.shape[1]
    if B.shape[0] != inner:
        raise ValueError("matmul: the inner dimensions differ")
    C = np.zeros((n, m))
    for i in range(n):
        for k in range(inner):
            a = A[i, k]
            for j in range(m):
                C[i, j] += a * B[k, j]
    return C


@kernel
def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A @ x for a 2-D A and a vector x (ValueError when the shapes do not match)."""
    if x.shape[0] != A.shape[1]:
        raise ValueError("matvec: the inner dimensions differ")
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        s = 0.0
        for k in range(A.shape[1]):
            s += A[i, k] * x[k]
        out[i] = s
    return out


# -- general square systems --------------------------------------------------------------
@kernel
def lu_solve(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, bool]:
    """(x, solved) with A x = b by Gaussian elimination with partial pivoting, in loops
    (numba's LAPACK-backed solve compiles several seconds of wrappers); ``solved`` False
    when a pivot is exactly zero (A singular), where LAPACK's solve raises."""
    n = len(b)
    M, x = A.copy(), b.copy()
    for col in range(n):
        pivot, best = col, abs(M[col, col])
        for r in range(col + 1, n):
            if abs(M[r, col]) > best:
                pivot, best = r, abs(M[r, col])
        if best == 0.0:
            return x, False
        if pivot != col:
            for j in range(n):
                M[col, j], M[pivot, j] = M[pivot, j], M[col, j]
            x[col], x[pivot] = x[pivot], x[col]
        for r in range(col + 1, n):
            factor = M[r, col] / M[col, col]
            if factor != 0.0:
                for j in range(col, n):
                    M[r, j] -= factor * M[col, j]
                x[r] -= factor * x[col]
    for r in range(n - 1, -1, -1):
        s = x[r]
        for j in range(r + 1, n):
            s -= M[r, j] * x[j]
        x[r] = s / M[r, r]
    return x, True


# -- symmetric positive-definite systems -------------------------------------------------
@kernel
def cholesky(A: np.ndarray) -> np.ndarray:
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
def cholesky_solve_many(L: np.ndarray, B: np.ndarray) -> np.ndarray:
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
def cholesky_solve(L: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with L L^T x = b (b: a vector), L from ``cholesky`` (``cholesky_solve_many``
    on one column)."""
    return cholesky_solve_many(L, np.ascontiguousarray(b).reshape(len(b), 1)).reshape(len(b))


@kernel
def solve_spd_by_cholesky(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with A x = b, A symmetric positive definite, b a vector: the compiled form of
    ``core.linalg.solve_spd`` (``cholesky`` and its substitutions)."""
    return cholesky_solve(cholesky(A), b)
