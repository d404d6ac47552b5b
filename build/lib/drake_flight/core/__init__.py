"""What every paper uses: errors, maths in the papers' conventions (``quaternion``,
``vec3``, ``linalg``), the Drake-state conversions (``state``), the scenario schema and
its loading (``scenario``, ``config``, ``validation``), the paper ``registry``, the
simulation runner (``simulation``), ``run`` and ``sweep``, logs, metrics, linearisation
and the OSQP set-up. It imports no paper package."""
