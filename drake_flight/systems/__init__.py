"""The LeafSystems of drake_flight (controllers, actuator and sensor models)."""
