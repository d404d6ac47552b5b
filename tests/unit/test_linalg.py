from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drake_flight.core.linalg import solve_spd


def test_solve_spd_matches_numpy_and_rejects_indefinite(rng):
    A = rng.normal(size=(7, 7))
    A = A @ A.T + np.eye(7)
    B = rng.normal(size=(7, 3))
    assert_allclose(solve_spd(A, B), np.linalg.solve(A, B), rtol=1e-10)
    assert_allclose(solve_spd(A, B[:, 0]), np.linalg.solve(A, B[:, 0]), rtol=1e-10)
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        solve_spd(-A, B)


def test_compiled_cholesky_solves_against_numpy(rng):
    """core.kernels' loop Cholesky (the ticks' SPD solves) against numpy's: factor,
    one and many right-hand sides, to 1e-10; a matrix that is not positive definite is
    refused."""
    from drake_flight.core.kernels import (
        cholesky,
        cholesky_solve,
        cholesky_solve_many,
        solve_spd_by_cholesky,
    )

    for n in (1, 6, 23):
        L0 = rng.normal(size=(n, n))
        A = L0 @ L0.T + n * np.eye(n)
        B = rng.normal(size=(n, 7))
        L = cholesky(A)
        assert_allclose(L, np.linalg.cholesky(A), rtol=0, atol=1e-10 * np.abs(A).max())
        assert_allclose(
            cholesky_solve(L, B[:, 0].copy()), np.linalg.solve(A, B[:, 0]), rtol=1e-10, atol=1e-12
        )
        assert_allclose(
            solve_spd_by_cholesky(A, B[:, 1].copy()),
            np.linalg.solve(A, B[:, 1]),
            rtol=1e-10,
            atol=1e-12,
        )
        assert_allclose(
            cholesky_solve_many(L, B[:, 1:]), np.linalg.solve(A, B[:, 1:]), rtol=1e-10, atol=1e-12
        )
    with pytest.raises(ValueError, match="not positive definite"):
        cholesky(np.array([[1.0, 2.0], [2.0, 1.0]]))


def test_compiled_products_match_numpy_for_every_layout(rng):
    """core.kernels' loop products (the ticks' ``@``) against numpy's on C-ordered,
    transposed and sliced operands, to 1e-12; operands whose shapes do not match are
    refused, not read out of bounds."""
    from drake_flight.core.kernels import matmul, matvec

    A, B, x = rng.normal(size=(7, 12)), rng.normal(size=(12, 5)), rng.normal(size=12)
    for a, b in ((A, B), (A.T.copy().T, B), (A[:, 2:9], B[2:9]), (B.T, A.T)):
        assert_allclose(matmul(a, b), a @ b, rtol=1e-12, atol=1e-12)
    for a, v in ((A, x), (B.T, x), (A[:, 3:], x[3:]), (A.T, rng.normal(size=7))):
        assert_allclose(matvec(a, v), a @ v, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="inner dimensions"):
        matmul(A, A)
    with pytest.raises(ValueError, match="inner dimensions"):
        matvec(A, x[:5])


def test_compiled_vector_and_quaternion_maths_match_numpy(rng):
    """core.kernels' 3-vector and quaternion helpers (the ticks' small maths) against
    their numpy forms in core.quaternion and numpy itself."""
    from drake_flight.core import kernels
    from drake_flight.core.quaternion import quat_inv, quat_mul, rotation, skew

    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        q, p = rng.normal(size=4), rng.normal(size=4)
        q /= np.linalg.norm(q)
        J = rng.normal(size=(3, 3))
        assert_allclose(kernels.cross(a, b), np.cross(a, b), rtol=0, atol=1e-14)
        assert_allclose(kernels.dot(a, b), a @ b, rtol=0, atol=1e-14)
        assert_allclose(kernels.qmul(q, p), quat_mul(q, p), rtol=0, atol=1e-14)
        assert_allclose(kernels.qconj(q), quat_inv(q), rtol=0, atol=0)
        assert_allclose(kernels.rotate(q, a), rotation(q) @ a, rtol=0, atol=1e-13)
        assert_allclose(kernels.rotation_matrix(3.0 * q), rotation(q), rtol=0, atol=1e-14)
        assert_allclose(kernels.skew(a), skew(a), rtol=0, atol=0)
        assert_allclose(kernels.matvec3(J.ravel(), a), J @ a, rtol=0, atol=1e-13)
        assert_allclose(
            kernels.sub(kernels.add(a, b), kernels.scale(2.0, b)), a - b, rtol=0, atol=1e-14
        )


def test_quaternion_of_rotation_inverts_the_rotation_matrix(rng):
    """``quaternion_of_rotation`` gives back the quaternion (w >= 0) of
    ``rotation_matrix`` at random quaternions and near the half turns about each axis,
    where each branch of Shepperd's method takes over."""
    from drake_flight.core import kernels

    quaternions = [rng.normal(size=4) for _ in range(20)]
    for axis in range(3):  # 179 degrees about x, y, z: 1 + 2 R_ii - trace is the largest
        q = np.zeros(4)
        q[0], q[1 + axis] = np.cos(np.radians(89.5)), np.sin(np.radians(89.5))
        quaternions.append(q)
    for q in quaternions:
        q = q / np.linalg.norm(q) * (1 if q[0] >= 0 else -1)
        R = kernels.rotation_matrix(q)
        assert_allclose(kernels.quaternion_of_rotation(R), q, rtol=0, atol=1e-14)


def test_kernel_layouts_pack_by_name_and_check_shapes():
    import numba

    from drake_flight.core.kernels import KernelLayout

    layout = KernelLayout(
        "Example", (("mass", ()), ("q_d", ("n",)), ("index", ("n",), int), ("J", (3, 3)))
    )
    packed = layout.pack({"n": 2}, mass=3, q_d=[1, 2], index=[4, 5], J=2 * np.eye(3))
    assert packed["mass"][0] == 3.0 and packed["index"].dtype == int
    assert_allclose(packed["J"][0], 2 * np.eye(3), rtol=0, atol=0)
    assert layout.slices({"n": 2}) == {
        "mass": slice(0, 1),
        "q_d": slice(1, 3),
        "index": slice(3, 5),
        "J": slice(5, 14),
    }
    read = numba.njit(
        lambda group: group[0].mass * group[0].q_d[1] + group[0].J[2, 2] + group[0].index[0]
    )
    assert read(packed) == 3 * 2 + 2 + 4
    with pytest.raises(ValueError, match=r"Example.q_d: shape \(3,\) expected"):
        layout.pack({"n": 3}, mass=3, q_d=[1, 2], index=[4, 5, 6], J=np.eye(3))
    with pytest.raises(ValueError, match="missing"):
        layout.pack({"n": 2}, mass=3)


def test_kernel_cache_is_keyed_by_every_file_that_defines_kernels(monkeypatch):
    """Every compiled kernel of the package lives in a file the cache's digest covers
    (a kernel compiled into another from an uncovered file could be loaded stale)."""
    import importlib
    import inspect
    import pkgutil

    import numba.core.registry

    import drake_flight
    from drake_flight.core.kernels import cache_dir, kernel_source_files, kernel_sources_tag

    covered = set(kernel_source_files())
    defining = set()
    for info in pkgutil.walk_packages(drake_flight.__path__, "drake_flight."):
        if info.name.endswith(".cli") or ".__main__" in info.name:
            continue
        module = importlib.import_module(info.name)
        for value in vars(module).values():
            if isinstance(value, numba.core.registry.CPUDispatcher):
                defining.add(Path(inspect.getsourcefile(value.py_func)).resolve())
    assert len(defining) >= 5
    assert defining <= covered, defining - covered
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert cache_dir().name == kernel_sources_tag()
