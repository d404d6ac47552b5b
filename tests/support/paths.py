"""Where the tests find the project and the optional real-robot models.

The real iCub / iRonCub URDFs are not shipped (licences, size): tests that need them look
in ``$DRAKE_FLIGHT_ICUB_MODELS``, else in ``../shared/models/icub`` beside the checkout,
and skip with a reason (visible in the summary) when neither is there.
"""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ICUB_MODELS = Path(
    os.environ.get("DRAKE_FLIGHT_ICUB_MODELS") or ROOT.parent / "shared" / "models" / "icub"
)
GENOVA04 = ICUB_MODELS / "iCubGenova04.urdf"
GAZEBO_V2_5 = ICUB_MODELS / "iCubGazeboV2_5.urdf"
#: The manual's stored measurements of the balancing reproduction (``balancing.reproduction``).
REPRODUCTION = ROOT / "docs" / "generated" / "balancing_reproduction.json"
IRONCUB_MK1 = ICUB_MODELS / "iRonCub-Mk1.urdf"


def needs(path):
    """Skip mark for a test (or a ``pytest.param``) that needs the real model ``path``."""
    return pytest.mark.skipif(
        not path.exists(),
        reason=f"{path.name} is not here: set "
        "DRAKE_FLIGHT_ICUB_MODELS to a folder with the real iCub "
        "URDFs (or keep ../shared/models/icub beside the checkout)",
    )
