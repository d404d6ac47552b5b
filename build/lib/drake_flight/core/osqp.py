"""OSQP through Drake's ``MathematicalProgram``, set up the way the controllers use it."""

from pydrake.solvers import OsqpSolver, SolverOptions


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
