"""A random floating-base plant state, shared by the humanoid tests."""

import numpy as np


def random_state(plant, rng, scale):
    """[unit quaternion, positions, velocities] with N(0, scale^2) entries."""
    x = np.concatenate([rng.normal(size=4), rng.normal(size=plant.num_positions() - 4) * scale,
                        rng.normal(size=plant.num_velocities()) * scale])
    x[:4] /= np.linalg.norm(x[:4])
    return x
