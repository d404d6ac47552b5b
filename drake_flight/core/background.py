"""Work done in a forked child process beside the simulation, on a machine with a second
core: a run's analyses that depend only on the model and gains (``in_background``), and
its figures, drawn by a child forked once the diagram is built that imports matplotlib
while the simulation runs and then waits for the logs (``InBackgroundLater``)."""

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
            _run_and_send(fn, args, write)
        finally:
            os._exit(0)
    os.close(write)
    return lambda: _receive(read, pid, fn, args)


def _run_and_send(fn: Callable[..., Any], args: tuple, write: int) -> None:
    """In a child: ``fn(*args)``'s result or error, pickled into the pipe ``write``
    (nothing when it does not pickle: the parent then does the work itself)."""
    try:
        outcome = (True, fn(*args))
    except BaseException as e:  # reported to the parent, which raises it
        outcome = (False, e)
    try:
        payload = pickle.dumps(outcome)
    except Exception:
        payload = b""
    with os.fdopen(write, "wb") as pipe:
        pipe.write(payload)


def _receive(read: int, pid: int, fn: Callable[..., Any], args: tuple) -> Any:
    """In the parent: what the child ``pid`` sent through ``read`` (its result, or its
    error raised here); ``fn(*args)`` here when it sent nothing or died."""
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


class InBackgroundLater:
    """``fn(*args)`` in a child forked now, on ``args`` sent later: the child runs
    ``warm_up()`` at once (e.g. imports), then waits for ``send(*args)``; ``wait()``
    returns its result (or raises what it raised). Where the child cannot report (it
    died, or its result or error does not pickle) ``wait`` runs ``fn`` here; ``cancel()``
    ends a child that will get no arguments. The child ignores Ctrl-C and leaves without
    running the parent's exit handlers."""

    def __init__(self, fn: Callable[..., Any], warm_up: Callable[[], Any] | None = None) -> None:
        self.fn, self.args = fn, None
        args_read, self._args_write = os.pipe()
        self._result_read, result_write = os.pipe()
        self.pid = os.fork()
        if self.pid == 0:  # the child
            os.close(self._args_write)
            os.close(self._result_read)
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                if warm_up is not None:
                    warm_up()
                with os.fdopen(args_read, "rb") as pipe:
                    data = pipe.read()
                if data:  # nothing: cancelled
                    _run_and_send(fn, pickle.loads(data), result_write)
            finally:
                os._exit(0)
        os.close(args_read)
        os.close(result_write)

    def send(self, *args: Any) -> None:
        """Give the child its arguments (once)."""
        self.args = args
        with os.fdopen(self._args_write, "wb") as pipe:
            pipe.write(pickle.dumps(args))

    def wait(self) -> Any:
        """The result of ``fn`` on the arguments sent."""
        return _receive(self._result_read, self.pid, self.fn, self.args or ())

    def cancel(self) -> None:
        """End the child without arguments (it sends nothing)."""
        os.close(self._args_write)
        os.close(self._result_read)
        os.waitpid(self.pid, 0)
