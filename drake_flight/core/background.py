"""Work done in a forked child process beside the simulation, on a machine with a second
core: a run's analyses that depend only on the model and gains (``in_background``), and
its figures, drawn by a child forked once the diagram is built that imports matplotlib
while the simulation runs and then waits for the logs (``InBackgroundLater``)."""

import contextlib
import gc
import os
import pickle
import signal
from collections.abc import Callable
from typing import Any


def second_core() -> bool:
    """Whether this process may use more than one core (fork is POSIX-only)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return hasattr(os, "fork") and (cores or 1) >= 2


def in_background(fn: Callable[..., Any], *args: Any, early: str | None = None) -> "InBackground":
    """Start ``fn(*args)`` in a forked child; returns an ``InBackground``: call it for
    the result (or what the child raised, raised here), ``join()`` for the child's end.
    ``early``: the name of a keyword of ``fn`` that takes a callback, which ``fn`` may
    call with its result before it returns (and go on, e.g. drawing figures): the result
    is then ready before the child ends. The child ignores Ctrl-C (the run in the
    foreground handles it) and leaves without running the parent's exit handlers. Where
    the child cannot report (it died, or its result or error does not pickle) the call
    runs ``fn`` here."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child
        os.close(read)
        _enter_child(0)
        try:
            _run_and_send(fn, args, write, early)
        finally:
            os._exit(0)
    os.close(write)
    return InBackground(fn, args, early, read, pid)


class InBackground:
    """A child started by ``in_background``: ``()`` is its result, ``join()`` waits for
    it to end (and raises what it raised after an early result)."""

    def __init__(self, fn: Callable[..., Any], args: tuple, early: str | None, read: int, pid: int):
        self.fn, self.args, self.early, self.pid = fn, args, early, pid
        self._pipe = os.fdopen(read, "rb")
        self._outcome: tuple | None = None

    def __call__(self) -> Any:
        if self._outcome is None:
            try:
                self._outcome = pickle.load(self._pipe)
            except Exception:  # the child died or could not send it: do the work here
                self.join()
                self._outcome = (True, _call(self.fn, self.args, self.early, lambda result: None))
        ok, value = self._outcome
        if not ok:
            raise value
        return value

    def join(self) -> None:
        """Wait for the child to end (once); after an early result, raise what the child
        raised after it."""
        if self.pid is None:
            return
        after = None
        if self.early and self._outcome is not None and not self._pipe.closed:
            with contextlib.suppress(Exception):
                after = pickle.load(self._pipe)  # what the child did after its result
        self._pipe.close()
        pid = self.pid
        _, status = os.waitpid(pid, 0)
        self.pid = None
        if after is not None and not after[0]:
            raise after[1]
        if self.early and after is None and self._outcome is not None and status != 0:
            raise ChildProcessError(
                f"the child {pid} that sent its result early ended abnormally "
                f"(wait status {status}) before it finished"
            )


#: The lowest priority (``os.nice``), for a child whose work may wait: a run's figure
#: drawer, whose warm-up (importing matplotlib) would otherwise be a third busy process
#: beside the simulation and the analyses on two cores.
IDLE_NICENESS = 19


def _enter_child(niceness: int) -> None:
    """A forked child's first step: it ignores Ctrl-C (the run in the foreground handles
    it); its numeric libraries use one thread each (``threadpoolctl``: numpy's and
    scipy's OpenBLAS start a thread per core, and the analyses' solves then took the
    simulation's core as well as their own: 0.13-0.27 s of a two-feet simulation's
    1.3-1.6 s, 0.06-0.10 s with one thread); it runs ``niceness`` nicer than the run
    (``IDLE_NICENESS`` for the figure drawer: with it at the run's priority, the
    simulation lost 0.2-0.3 s of a 10 s two-feet run to the three busy processes, and the
    run as a whole gained nothing; the analyses stay at the run's priority, since the
    figures wait for their result); and what it inherited is frozen out of its garbage
    collections (``gc.freeze``): a full collection would otherwise walk the parent's
    whole heap and copy every page it touches (a two-feet balancer's analyses: 0.17 s of
    such a collection against 0.04 s, 1.85 s against 1.68 s in all)."""
    from threadpoolctl import threadpool_limits

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threadpool_limits(limits=1)
    if niceness:
        with contextlib.suppress(OSError):
            os.nice(niceness)
    gc.freeze()


def _call(fn: Callable[..., Any], args: tuple, early: str | None, send: Callable) -> Any:
    """``fn(*args)``, with ``send`` as its ``early`` keyword if it has one."""
    return fn(*args, **({early: send} if early else {}))


def _run_and_send(
    fn: Callable[..., Any], args: tuple, write: int, early: str | None = None
) -> None:
    """In a child: ``fn(*args)``'s result or error, pickled into the pipe ``write``
    (nothing when it does not pickle: the parent then does the work itself). With
    ``early``, the result goes as soon as ``fn`` hands it to that keyword's callback,
    and how ``fn`` ended (None, or its error) follows."""
    pipe = os.fdopen(write, "wb")
    sent = []

    def send(outcome: tuple) -> None:
        if pipe.closed:
            return
        try:
            pipe.write(pickle.dumps(outcome))
            pipe.flush()
            sent.append(outcome)
        except Exception:  # it does not pickle (or nobody reads): send nothing more
            with contextlib.suppress(Exception):
                pipe.close()

    try:
        result = _call(fn, args, early, lambda result: sent or send((True, result)))
        send((True, None) if sent else (True, result))
    except BaseException as e:  # reported to the parent, which raises it
        send((False, e))
    finally:
        with contextlib.suppress(Exception):
            pipe.close()


class InBackgroundLater:
    """``fn(*args)`` in a child forked now, on ``args`` sent later: the child runs
    ``warm_up()`` at once (e.g. imports), then waits for ``send(*args)``; ``wait()``
    returns its result (or raises what it raised). Where the child cannot report (it
    died, or its result or error does not pickle) ``wait`` runs ``fn`` here; ``cancel()``
    ends a child that will get no arguments. The child ignores Ctrl-C, runs ``niceness``
    nicer than this process (``os.nice``; e.g. ``IDLE_NICENESS``) and leaves without
    running the parent's exit handlers."""

    def __init__(
        self,
        fn: Callable[..., Any],
        warm_up: Callable[[], Any] | None = None,
        niceness: int = 0,
    ) -> None:
        self.fn, self.args = fn, None
        args_read, self._args_write = os.pipe()
        self._result_read, result_write = os.pipe()
        self.pid = os.fork()
        if self.pid == 0:  # the child
            os.close(self._args_write)
            os.close(self._result_read)
            _enter_child(niceness)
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
        waiting = InBackground(self.fn, self.args or (), None, self._result_read, self.pid)
        try:
            return waiting()
        finally:
            waiting.join()

    def cancel(self) -> None:
        """End the child without arguments (it sends nothing)."""
        os.close(self._args_write)
        os.close(self._result_read)
        os.waitpid(self.pid, 0)
