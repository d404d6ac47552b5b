"""Model quantities computed from a MultibodyPlant (momentum matrices, thrust maps)."""
