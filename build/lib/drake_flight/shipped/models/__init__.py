# Makes this folder the package drake_flight.shipped.models (see pyproject.toml), so the
# robot models ship inside the wheel and importlib.resources finds them.
