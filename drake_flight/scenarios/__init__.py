"""Scenario files (YAML under ``diagrams/``), their typed configs, builders and runs."""
