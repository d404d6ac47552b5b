# Makes this folder the package drake_flight.shipped.diagrams (see pyproject.toml), so the
# built-in scenarios ship inside the wheel and importlib.resources finds them.
