"""Writing and reading a run's folder: ``log.npz``, ``summary.json``, ``replay.html``."""

import json
from pathlib import Path

import numpy as np


def save_log(path, logs):
    """``log.npz``: ``time`` (N,) and one array per signal (N, k), SI units."""
    np.savez_compressed(path, **{k: np.asarray(v) for k, v in logs.items()})


def load_log(path):
    """The dict written by ``save_log``."""
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return None if not np.isfinite(x) else float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    return x


def save_summary(path, summary):
    Path(path).write_text(json.dumps(_jsonable(summary), indent=2) + "\n")


def save_replay(path, meshcat):
    """Self-contained HTML of Meshcat's scene and recording (viewable offline)."""
    Path(path).write_text(meshcat.StaticHtml())
