"""``core.background.in_background``: a forked child's result, its error, and the
fall-back when it cannot report."""

import os

import pytest

from drake_flight.core.background import in_background, second_core

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="fork is POSIX-only")


def child_pid_and_square(x):
    return os.getpid(), x * x


def test_the_child_computes_in_another_process():
    pid, square = in_background(child_pid_and_square, 7)()
    assert square == 49 and pid != os.getpid()


def fails(message):
    raise ValueError(message)


def test_the_childs_error_is_raised_in_the_parent():
    wait = in_background(fails, "bad gain")
    with pytest.raises(ValueError, match="bad gain"):
        wait()


def unpicklable(calls):
    calls.append(os.getpid())
    return lambda: None  # a result that cannot cross the pipe


def test_a_result_that_cannot_be_sent_is_computed_here():
    calls = []
    result = in_background(unpicklable, calls)()
    assert callable(result) and calls == [os.getpid()]  # the child's append stayed there


def test_second_core_matches_the_affinity():
    assert second_core() == (len(os.sched_getaffinity(0)) >= 2)


def writes_its_pid(scenario, out, figures):
    (out / "analyses.pid").write_text(str(os.getpid()))
    return {}


def test_a_run_whose_simulation_raises_leaves_no_child_behind(tmp_path):
    from drake_flight.core.run import write_single_run

    def simulate(**_):
        raise ValueError("bad build")

    with pytest.raises(ValueError, match="bad build"):
        write_single_run(
            simulate,
            None,
            None,
            tmp_path,
            duration_s=None,
            meshcat=None,
            progress=False,
            analyses=writes_its_pid,
        )
    if second_core():  # the analyses ran in a child: it was collected
        pid = int((tmp_path / "analyses.pid").read_text())
        assert pid != os.getpid()
        with pytest.raises(ChildProcessError):
            os.waitpid(pid, os.WNOHANG)
