"""Work done in a forked child process beside the simulation (a run's analyses that
depend only on the model and gains, and their figures), on a machine with a second core."""

import os
import pickle
import signal
from collections.abc import Callable
from typing import Any


def second_core() -> bool:
    """Whether this process may use more than one core (fork is POSIX-only)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return hasattr(os, "fork") and (cores or 1) >= 2


def in_background(fn: Callable[..., Any], *args: Any) -> Callable[[], Any]:
    """Start ``fn(*args)`` in a forked child; returns ``wait()``, which returns its result
    (or raises what it raised). The child ignores Ctrl-C (the run in the foreground
    handles it) and leaves without running the parent's exit handlers. Where the child
    cannot report (it died, or its result or error does not pickle) ``wait`` runs ``fn``
    here."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child
        os.close(read)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            try:
                outcome = (True, fn(*args))
            except BaseException as e:  # reported to the parent, which raises it
                outcome = (False, e)
            try:
                payload = pickle.dumps(outcome)
            except Exception:  # nothing sent: the parent does the work itself
                payload = b""
            with os.fdopen(write, "wb") as pipe:
                pipe.write(payload)
        finally:
            os._exit(0)
    os.close(write)

    def wait() -> Any:
        with os.fdopen(read, "rb") as pipe:
            data = pipe.read()
        os.waitpid(pid, 0)
        try:
            ok, value = pickle.loads(data)
        except Exception:  # the child died or could not send it: do the work here
            return fn(*args)
        if not ok:
            raise value
        return value

    return wait
