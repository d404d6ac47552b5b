"""Quaternion and rotation helpers in the papers' conventions."""
