"""OSQP through Drake's ``MathematicalProgram``, set up the way the controllers use it,
the exact short-cut tried before it, and the QP controllers' failure policy.

The short-cut: the KKT solution of the QP with a guessed active set (the previous
tick's, then none) is its optimum exactly when it is feasible and its multipliers are
>= 0. ``exact_qp_solution`` is the readable numpy form; ``compiled_exact_qp_solution``
(equalities and inequality rows, the balancer's QP (16)) and ``exact_box_qp_solution``
(a box alone, the flight QP (23)) are the compiled ones the ticks call."""

import numpy as np
from pydrake.solvers import OsqpSolver, SolverOptions

from drake_flight.core.errors import QpFailure
from drake_flight.core.kernels import kernel, lu_solve, solve_spd_by_cholesky


def osqp(*, eps, max_iter=20000, **settings):
    """(OsqpSolver, SolverOptions) as the controllers use them: warm-started, silent, no
    polishing (its messages go to stdout and the default tolerances suffice), absolute
    and relative tolerance ``eps``; ``settings``: further OSQP settings by name."""
    solver, options = OsqpSolver(), SolverOptions()
    for name, value in (
        ("polishing", 0),
        ("warm_starting", 1),
        ("verbose", 0),
        ("eps_abs", eps),
        ("eps_rel", eps),
        ("max_iter", max_iter),
        *settings.items(),
    ):
        options.SetOption(solver.id(), name, value)
    return solver, options


def qp_failure_policy(t, solved, counts, *, max_ticks, what, cause=""):
    """The QP controllers' failure policy: a failed tick keeps the last good solution, at
    most ``max_ticks`` ticks in a row; one more raises ``QpFailure`` naming ``what`` and
    the likely ``cause``. ``counts``: (consecutive, total) failures before this tick;
    returns them after it as a tuple of floats (the controllers keep them in discrete
    state)."""
    consecutive, total = counts
    if solved:
        return 0.0, float(total)
    consecutive, total = consecutive + 1, total + 1
    if consecutive > max_ticks:
        raise QpFailure(
            t,
            f"{what} failed {int(consecutive)} ticks in a row (the last good "
            f"solution is kept for at most {max_ticks}): {cause}",
        )
    return float(consecutive), float(total)


def kkt_solution(H, g, A, b, C_w=None, d_w=None):
    """z = (x, the equalities' multipliers, the working rows' multipliers) of the KKT
    system of min 1/2 x^T H x + g^T x s.t. A x = b and the working rows C_w x = d_w (none
    by default); ``np.linalg.LinAlgError`` when it is singular."""
    n, m = len(g), len(b)
    C_w = np.zeros((0, n)) if C_w is None else C_w
    d_w = np.zeros(0) if d_w is None else d_w
    w = len(d_w)
    kkt = np.zeros((n + m + w, n + m + w))
    kkt[:n, :n] = H
    kkt[:n, n : n + m], kkt[n : n + m, :n] = A.T, A
    kkt[:n, n + m :], kkt[n + m :, :n] = C_w.T, C_w
    return np.linalg.solve(kkt, np.concatenate([-g, b, d_w]))


def active_set_minimum(H, g, A, b, C, d, active, tol=1e-9):
    """argmin 1/2 f^T H f + g^T f s.t. A f = b, C f <= d, if ``active`` (bool per row of
    C) is its active set, else None: the KKT system with the active rows as equalities,
    accepted when the solution satisfies every row of C (to ``tol``, relative) and the
    active rows' multipliers are >= 0 -- then it is the optimum exactly (a convex QP's
    KKT conditions). An empty ``active`` is the equality-constrained minimiser."""
    try:
        z = kkt_solution(H, g, A, b, C[active], d[active])
    except np.linalg.LinAlgError:  # dependent active rows
        return None
    f, multipliers = z[: len(g)], z[len(g) + len(b) :]
    scale = 1.0 + np.abs(d).max()
    if np.all(C @ f <= d + tol * scale) and np.all(multipliers >= -tol * scale):
        return f
    return None


def equality_constrained_minimum(H, g, A, b):
    """argmin 1/2 x^T H x + g^T x s.t. A x = b (the QP without its inequalities; the
    authors' fallback for a failed solve)."""
    return kkt_solution(H, g, A, b)[: len(g)]


def exact_qp_solution(H, g, A, b, C, d, hint=None):
    """(x, active set) of min 1/2 x^T H x + g^T x s.t. A x = b, C x <= d when it follows
    exactly from a KKT solve with the ``hint`` (a previous tick's active set, bool per
    row of C) or no inequality active (``active_set_minimum``); None when neither is the
    optimum (then OSQP's turn)."""
    guesses = [np.zeros(len(d), bool)]  # the hint first: active sets change slowly
    if hint is not None and hint.any():
        guesses.insert(0, hint)
    for active in guesses:
        x = active_set_minimum(H, g, A, b, C, d, active)
        if x is not None:
            return x, active
    return None


def active_rows(C, d, x, tol=1e-6):
    """The rows of C x <= d that ``x`` (e.g. OSQP's solution) meets within ``tol``
    (relative): the active-set hint for the next tick."""
    return C @ x >= d - tol * (1.0 + np.abs(d).max())


@kernel
def box_qp_minimum(H, g, lo, hi, active, tol=1e-9):
    """Compiled ``active_set_minimum`` for a box lo <= x <= hi alone (no equalities):
    ``active`` (int8 per variable: 1 at hi, -1 at lo, 0 free) fixes the active
    variables at their bounds and the free ones solve H_ff x_f = -(g_f + H_fa x_a).
    Returns (x, accepted): accepted when x is within the box (``tol``, relative to
    1 + max |bound|, as ``active_set_minimum``) and the multipliers (the gradient
    H x + g, signed by the bound) are >= 0: then x is the optimum exactly. H must be
    positive definite."""
    n = len(g)
    x = np.empty(n)
    free = np.empty(n, np.int64)
    n_free = 0
    scale = 1.0
    for i in range(n):
        scale = max(scale, 1.0 + abs(lo[i]), 1.0 + abs(hi[i]))
        if active[i] == 1:
            x[i] = hi[i]
        elif active[i] == -1:
            x[i] = lo[i]
        else:
            free[n_free] = i
            n_free += 1
    H_ff, rhs = np.empty((n_free, n_free)), np.empty(n_free)
    for a in range(n_free):
        i = free[a]
        value = -g[i]
        for j in range(n):
            if active[j] != 0:
                value -= H[i, j] * x[j]
        rhs[a] = value
        for b in range(n_free):
            H_ff[a, b] = H[i, free[b]]
    if n_free > 0:
        x_free = solve_spd_by_cholesky(H_ff, rhs)
        for a in range(n_free):
            x[free[a]] = x_free[a]
    margin = tol * scale
    gradient = H @ x + g
    for i in range(n):
        if x[i] < lo[i] - margin or x[i] > hi[i] + margin:
            return x, False
        if (active[i] == 1 and gradient[i] > margin) or (active[i] == -1 and gradient[i] < -margin):
            return x, False
    return x, True


@kernel
def exact_box_qp_solution(H, g, lo, hi, hint):
    """Compiled ``exact_qp_solution`` for a box alone: (x, active, accepted) from the
    ``hint`` (int8 per variable, see ``box_qp_minimum``), else with no bound active;
    accepted False: neither is the optimum (OSQP's turn)."""
    if np.any(hint != 0):
        x, accepted = box_qp_minimum(H, g, lo, hi, hint)
        if accepted:
            return x, hint.copy(), True
    none = np.zeros(len(g), np.int8)
    x, accepted = box_qp_minimum(H, g, lo, hi, none)
    return x, none, accepted


def box_active(lo, hi, x, tol=1e-6):
    """The bounds that ``x`` meets within ``tol`` (relative, as ``active_rows``), as the
    int8 hint of ``exact_box_qp_solution`` (1 at hi, -1 at lo, 0 free)."""
    span = tol * (1.0 + max(np.abs(lo).max(), np.abs(hi).max()))
    return (x >= hi - span).astype(np.int8) - (x <= lo + span).astype(np.int8)


@kernel
def kkt_minimum(H, g, A, b, C, d, active, tol=1e-9):
    """Compiled ``active_set_minimum``: (x, accepted) for ``active`` (bool per row of
    C); accepted False also when the KKT matrix is singular (dependent active rows).
    Built and solved in loops (``core.kernels.lu_solve``)."""
    n, m = len(g), len(b)
    rows = np.nonzero(active)[0]
    size = n + m + len(rows)
    kkt, rhs = np.zeros((size, size)), np.empty(size)
    for i in range(n):
        rhs[i] = -g[i]
        for j in range(n):
            kkt[i, j] = H[i, j]
        for r in range(m):
            kkt[i, n + r] = A[r, i]
            kkt[n + r, i] = A[r, i]
    for r in range(m):
        rhs[n + r] = b[r]
    for a in range(len(rows)):
        for i in range(n):
            kkt[i, n + m + a] = C[rows[a], i]
            kkt[n + m + a, i] = C[rows[a], i]
        rhs[n + m + a] = d[rows[a]]
    z, solved = lu_solve(kkt, rhs)
    if not solved:  # singular: dependent active rows
        return np.zeros(n), False
    x = z[:n].copy()
    margin = tol * (1.0 + np.abs(d).max()) if len(d) else tol
    if np.any(C @ x > d + margin) or np.any(z[n + m :] < -margin):
        return x, False
    return x, True


@kernel
def compiled_exact_qp_solution(H, g, A, b, C, d, hint):
    """Compiled ``exact_qp_solution``: (x, active, accepted) from the ``hint`` (bool per
    row of C; all False: none), else with no inequality active; accepted False: neither
    is the optimum (OSQP's turn)."""
    if np.any(hint):
        x, accepted = kkt_minimum(H, g, A, b, C, d, hint)
        if accepted:
            return x, hint.copy(), True
    none = np.zeros(len(d), np.bool_)
    x, accepted = kkt_minimum(H, g, A, b, C, d, none)
    return x, none, accepted
