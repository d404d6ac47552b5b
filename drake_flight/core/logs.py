"""Writing and reading a run's folder: ``log.npz``, ``summary.json``, ``replay.html``.

Each is written whole (``core.folders.write_file``: a temporary name renamed into place).
"""

import json
import zipfile
from pathlib import Path

import numpy as np

from drake_flight.core.folders import write_file


def save_log(path, logs):
    """``log.npz``: ``time`` (N,) and one array per signal (N, k), SI units."""
    arrays = {k: np.asarray(v) for k, v in logs.items()}
    write_file(path, lambda f: np.savez_compressed(f, **arrays))


def load_log(path):
    """The dict written by ``save_log``; ``ValueError`` naming the file for one that is
    not a readable ``.npz`` (truncated, another format) or holds no ``time``, or whose
    signals are not one row per sample."""
    try:
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, np.lib.npyio.NpzFile):  # a plain .npy array
            raise ValueError("a single array, not an archive of signals")
        with data:
            logs = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as e:
        raise ValueError(f"{path}: not a readable log.npz ({' '.join(str(e).split())[:80]})") from e
    time = logs.get("time")
    if time is None or time.ndim != 1:
        raise ValueError(f"{path}: no 1-D 'time' signal")
    short = [k for k, v in logs.items() if len(time) not in v.shape[:2]]
    if short:
        raise ValueError(f"{path}: signals shorter than 'time' ({', '.join(short[:5])})")
    return logs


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
    write_file(path, json.dumps(_jsonable(summary), indent=2) + "\n")


def load_summary(path):
    """A ``summary.json`` as a dict; ``ValueError`` naming the file for one that is not
    a JSON object (truncated, damaged)."""
    try:
        summary = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: not readable JSON ({' '.join(str(e).split())[:80]})") from e
    if not isinstance(summary, dict):
        raise ValueError(f"{path}: not a JSON object")
    return summary


def save_replay(path, meshcat):
    """Self-contained HTML of Meshcat's scene and recording (viewable offline)."""
    write_file(path, meshcat.StaticHtml())
