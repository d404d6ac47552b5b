"""Robot descriptions: data in ``models/sdf`` of the project, geometry maths here."""

from pathlib import Path

#: Folder of the robot models shipped with the project (``<project>/models/sdf``).
MODELS_DIR = Path(__file__).resolve().parents[2] / "models" / "sdf"

#: Gravitational acceleration (m/s^2), the magnitude of MultibodyPlant's default gravity.
GRAVITY = 9.81
