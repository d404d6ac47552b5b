"""``drake-flight`` in a child process, as a user runs it (its exit code, its stderr)."""

import os
import subprocess
import sys


def cli(*argv, cwd=None, timeout=600, env=None):
    """``python -m drake_flight.cli ARGV`` with ``env`` added to this environment; the
    ``CompletedProcess`` (text stdout and stderr)."""
    return subprocess.run(
        [sys.executable, "-m", "drake_flight.cli", *argv],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        env=None if env is None else {**os.environ, **env},
    )
