"""Where the shipped robot models and scenarios are, in a source checkout or a wheel.

The project keeps them at its top level (``models/sdf/``, ``diagrams/``); packaging maps
those folders to the packages ``drake_flight.shipped.models`` and
``drake_flight.shipped.diagrams`` (``pyproject.toml``), so ``importlib.resources`` finds
them the same way in an editable install and in an installed wheel.
"""

from importlib.resources import files
from pathlib import Path


def _folder(package):
    return Path(str(files(package)))


#: Folder of the robot models shipped with the project (``models/sdf`` in the source).
MODELS_DIR = _folder("drake_flight.shipped.models")

#: Folder of the built-in scenarios (``diagrams`` in the source).
DIAGRAMS_DIR = _folder("drake_flight.shipped.diagrams")
