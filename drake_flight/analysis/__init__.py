"""Logs, figures, metrics and linearisation of runs."""
