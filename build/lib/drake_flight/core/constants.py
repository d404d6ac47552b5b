"""Physical constants shared by the papers."""

#: Gravitational acceleration (m/s^2), the magnitude of MultibodyPlant's default gravity.
GRAVITY = 9.81
