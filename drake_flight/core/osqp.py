"""OSQP through Drake's ``MathematicalProgram``, set up the way the controllers use it,
and the QP controllers' failure policy."""

import numpy as np
from pydrake.solvers import OsqpSolver, SolverOptions

from drake_flight.core.errors import QpFailure


def osqp(*, eps, max_iter=20000, **settings):
    """(OsqpSolver, SolverOptions) as the controllers use them: warm-started, silent, no
    polishing (its messages go to stdout and the default tolerances suffice), absolute
    and relative tolerance ``eps``; ``settings``: further OSQP settings by name."""
    solver, options = OsqpSolver(), SolverOptions()
    for name, value in (("polishing", 0), ("warm_starting", 1), ("verbose", 0),
                        ("eps_abs", eps), ("eps_rel", eps), ("max_iter", max_iter),
                        *settings.items()):
        options.SetOption(solver.id(), name, value)
    return solver, options


def qp_failure_policy(t, solved, counts, *, max_ticks, what, cause=""):
    """The QP controllers' failure policy: a failed tick keeps the last good solution, at
    most ``max_ticks`` ticks in a row; one more raises ``QpFailure`` naming ``what`` and
    the likely ``cause``. ``counts``: (consecutive, total) failures before this tick;
    returns them after it (the controllers keep them in discrete state)."""
    consecutive, total = counts
    if solved:
        return np.array([0.0, total])
    consecutive, total = consecutive + 1, total + 1
    if consecutive > max_ticks:
        raise QpFailure(t, f"{what} failed {int(consecutive)} ticks in a row (the last good "
                        f"solution is kept for at most {max_ticks}): {cause}")
    return np.array([consecutive, total])
