"""OSQP through Drake's ``MathematicalProgram``, set up the way the controllers use it,
the exact short-cut tried before it, and the QP controllers' failure policy.

The short-cut: the KKT solution of the QP with a guessed active set is its optimum
exactly when it is feasible and its multipliers are >= 0. From the previous tick's
active set (then, if that fails, from none), primal-dual active-set steps refine the
guess -- the rows the solution violates join it, the rows with a negative multiplier
leave -- for at most ``ACTIVE_SET_STEPS`` KKT solves; OSQP answers only when they end
without a verified optimum. ``exact_qp_solution`` is the readable numpy form;
``compiled_exact_qp_solution`` (equalities and inequality rows, the balancer's QP (16))
and ``exact_box_qp_solution`` (a box alone, the flight QP (23)) are the compiled ones
the ticks call; tests hold them to each other."""

import numpy as np
from pydrake.solvers import OsqpSolver, SolverOptions

from drake_flight.core.errors import QpFailure
from drake_flight.core.kernels import kernel, lu_solve, matvec, solve_spd_by_cholesky

#: KKT solves per guess of the short-cut (a tick's active set changes by a row or two: in
#: the two-feet balancer's runs every QP OSQP used to answer took at most 3).
ACTIVE_SET_STEPS = 8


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


def active_set_step(H, g, A, b, C, d, active, tol=1e-9):
    """One primal-dual active-set step of min 1/2 f^T H f + g^T f s.t. A f = b, C f <= d
    from ``active`` (bool per row of C): (f, the next active set, optimal) with f the KKT
    solution with the active rows as equalities, optimal when it satisfies every row (to
    ``tol``, relative to 1 + max |d|) and the active rows' multipliers are >= 0 -- then f
    is the optimum exactly (a convex QP's KKT conditions); the next set drops the rows
    with a negative multiplier and adds the violated ones. None when the KKT system is
    singular (dependent active rows, or more of them and the equalities than unknowns)."""
    if len(b) + np.count_nonzero(active) > len(g):
        return None
    try:
        z = kkt_solution(H, g, A, b, C[active], d[active])
    except np.linalg.LinAlgError:
        return None
    f, multipliers = z[: len(g)], np.zeros(len(d))
    multipliers[active] = z[len(g) + len(b) :]
    margin = tol * (1.0 + np.abs(d).max()) if len(d) else tol
    violated, negative = C @ f > d + margin, active & (multipliers < -margin)
    return f, (active & ~negative) | violated, not violated.any() and not negative.any()


def active_set_minimum(H, g, A, b, C, d, active, tol=1e-9):
    """argmin 1/2 f^T H f + g^T f s.t. A f = b, C f <= d if ``active`` (bool per row of
    C) is its active set (``active_set_step`` says optimal), else None. An empty
    ``active`` is the equality-constrained minimiser."""
    step = active_set_step(H, g, A, b, C, d, active, tol)
    return step[0] if step is not None and step[2] else None


def equality_constrained_minimum(H, g, A, b):
    """argmin 1/2 x^T H x + g^T x s.t. A x = b (the QP without its inequalities; the
    authors' fallback for a failed solve)."""
    return kkt_solution(H, g, A, b)[: len(g)]


def exact_qp_solution(H, g, A, b, C, d, hint=None):
    """(x, active set) of min 1/2 x^T H x + g^T x s.t. A x = b, C x <= d by at most
    ``ACTIVE_SET_STEPS`` ``active_set_step``s from the ``hint`` (a previous tick's active set, bool
    per row of C), then, if those end without the optimum, from no row active; None when
    neither reaches it (then OSQP's turn)."""
    starts = [np.zeros(len(d), bool)]  # the hint first: active sets change slowly
    if hint is not None and hint.any():
        starts.insert(0, hint)
    for active in starts:
        for _ in range(ACTIVE_SET_STEPS):
            step = active_set_step(H, g, A, b, C, d, active)
            if step is None:
                break
            x, after, optimal = step
            if optimal:
                return x, active
            active = after
    return None


def active_rows(C, d, x, tol=1e-6):
    """The rows of C x <= d that ``x`` (e.g. OSQP's solution) meets within ``tol``
    (relative): the active-set hint for the next tick."""
    return C @ x >= d - tol * (1.0 + np.abs(d).max())


@kernel
def box_qp_step(H, g, lo, hi, active, tol=1e-9):
    """Compiled ``active_set_step`` for a box lo <= x <= hi alone (no equalities):
    ``active`` (int8 per variable: 1 at hi, -1 at lo, 0 free) fixes the active
    variables at their bounds and the free ones solve H_ff x_f = -(g_f + H_fa x_a).
    Returns (x, the next active set, optimal): optimal when x is within the box (``tol``,
    relative to 1 + max |bound|, as ``active_set_step``) and the multipliers (the
    gradient H x + g, signed by the bound) are >= 0: then x is the optimum exactly; the
    next set frees the bounds with a wrong-signed multiplier and fixes the violated
    ones. H must be positive definite."""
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
    gradient = matvec(H, x) + g
    after = active.copy()
    optimal = True
    for i in range(n):
        if x[i] < lo[i] - margin:
            after[i], optimal = -1, False
        elif x[i] > hi[i] + margin:
            after[i], optimal = 1, False
        elif (active[i] == 1 and gradient[i] > margin) or (
            active[i] == -1 and gradient[i] < -margin
        ):
            after[i], optimal = 0, False
    return x, after, optimal


@kernel
def exact_box_qp_solution(H, g, lo, hi, hint):
    """Compiled ``exact_qp_solution`` for a box alone: (x, active, accepted) by at most
    ``ACTIVE_SET_STEPS`` ``box_qp_step``s from the ``hint`` (int8 per variable, see
    ``box_qp_step``), then from no bound active; accepted False: neither reaches the
    optimum (OSQP's turn)."""
    x = np.zeros(len(g))
    for start in range(2):
        if start == 0 and not np.any(hint != 0):
            continue
        active = hint.copy() if start == 0 else np.zeros(len(g), np.int8)
        for _ in range(ACTIVE_SET_STEPS):
            x, after, optimal = box_qp_step(H, g, lo, hi, active)
            if optimal:
                return x, active, True
            active = after
    return x, np.zeros(len(g), np.int8), False


def box_active(lo, hi, x, tol=1e-6):
    """The bounds that ``x`` meets within ``tol`` (relative, as ``active_rows``), as the
    int8 hint of ``exact_box_qp_solution`` (1 at hi, -1 at lo, 0 free)."""
    span = tol * (1.0 + max(np.abs(lo).max(), np.abs(hi).max()))
    return (x >= hi - span).astype(np.int8) - (x <= lo + span).astype(np.int8)


@kernel
def kkt_step(H, g, A, b, C, d, active, tol=1e-9):
    """Compiled ``active_set_step``: (x, the next active set, optimal, solved) for
    ``active`` (bool per row of C); solved False when the KKT matrix is singular
    (dependent active rows, or more of them and the equalities than unknowns). Built and
    solved in loops (``core.kernels.lu_solve``)."""
    n, m = len(g), len(b)
    rows = np.nonzero(active)[0]
    if m + len(rows) > n:
        return np.zeros(n), active.copy(), False, False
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
    after = active.copy()
    if not solved:
        return np.zeros(n), after, False, False
    x = z[:n].copy()
    margin = tol * (1.0 + np.abs(d).max()) if len(d) else tol
    optimal = True
    for a in range(len(rows)):
        if z[n + m + a] < -margin:
            after[rows[a]], optimal = False, False
    Cx = matvec(C, x)
    for r in range(len(d)):
        if Cx[r] > d[r] + margin:
            after[r], optimal = True, False
    return x, after, optimal, True


@kernel
def compiled_exact_qp_solution(H, g, A, b, C, d, hint):
    """Compiled ``exact_qp_solution``: (x, active, accepted) by at most ``ACTIVE_SET_STEPS``
    ``kkt_step``s from the ``hint`` (bool per row of C; all False: none), then from no
    row active; accepted False: neither reaches the optimum (OSQP's turn)."""
    x = np.zeros(len(g))
    for start in range(2):
        if start == 0 and not np.any(hint):
            continue
        active = hint.copy() if start == 0 else np.zeros(len(d), np.bool_)
        for _ in range(ACTIVE_SET_STEPS):
            x, after, optimal, solved = kkt_step(H, g, A, b, C, d, active)
            if not solved:
                break
            if optimal:
                return x, active, True
            active = after
    return x, np.zeros(len(d), np.bool_), False
