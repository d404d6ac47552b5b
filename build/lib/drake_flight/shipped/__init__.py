"""Data shipped with drake_flight: ``models`` (robot models, the project's ``models/sdf``)
and ``diagrams`` (built-in scenarios, the project's ``diagrams``), mapped here by
``pyproject.toml``; see ``drake_flight.core.resources``."""
