"""``core.background``: a forked child's result, its error, and the fall-back when it
cannot report (``in_background``, and ``InBackgroundLater``, whose child gets its
arguments after it was forked); a run whose simulation raises leaves no child behind."""

import json
import os

import pytest

from drake_flight.core.background import (
    IDLE_NICENESS,
    InBackgroundLater,
    in_background,
    second_core,
)

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="fork is POSIX-only")


def child_pid_and_square(x):
    return os.getpid(), x * x


def test_the_child_computes_in_another_process():
    pid, square = in_background(child_pid_and_square, 7)()
    assert square == 49 and pid != os.getpid()


def frozen_and_collectable():
    """In a child: how many objects are frozen, and whether a new cycle is still
    collected."""
    import gc
    import weakref

    class Node:
        pass

    a, b = Node(), Node()
    a.other, b.other = b, a
    alive = weakref.ref(a)
    del a, b
    gc.collect()
    return gc.get_freeze_count(), alive() is None


def test_the_child_leaves_what_it_inherited_out_of_its_collections():
    import gc

    inherited = len(gc.get_objects())
    frozen, collected = in_background(frozen_and_collectable)()
    assert frozen >= 0.9 * inherited and collected
    assert gc.get_freeze_count() == 0  # the parent's collections are as they were
    later = InBackgroundLater(frozen_and_collectable)
    later.send()
    frozen, collected = later.wait()
    assert frozen >= 0.9 * inherited and collected


def niceness():
    return os.nice(0)


def test_a_later_child_runs_as_nice_as_asked_and_the_parent_is_unchanged():
    # a run's figure drawer warms up beside the simulation and the analyses: three busy
    # processes on two cores, and the drawer's is the work that may wait
    here = os.nice(0)
    if here >= 19:
        pytest.skip("this process already runs at the lowest priority")
    assert in_background(niceness)() == here  # the analyses: the run's priority
    later = InBackgroundLater(niceness, niceness=IDLE_NICENESS)
    later.send()
    assert later.wait() == min(here + IDLE_NICENESS, 19)
    assert os.nice(0) == here


def test_a_run_draws_its_figures_in_a_child_at_the_lowest_priority(tmp_path, monkeypatch):
    from drake_flight.core import run as run_module
    from drake_flight.core.config import load_scenario

    asked = []

    class Recorded(InBackgroundLater):
        def __init__(self, *args, **kwargs):
            asked.append(kwargs.get("niceness", 0))
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(run_module, "InBackgroundLater", Recorded)
    run_module.run(
        scenario=load_scenario("hexarotor_three_phase", ["run.duration_s=0.2"]),
        out_dir=tmp_path / "run",
        progress=False,
        log=lambda *args, **kwargs: None,
        outputs=("figures",),
    )
    assert asked == [IDLE_NICENESS]


def thread_pools():
    from threadpoolctl import threadpool_info

    return [(pool["internal_api"], pool["num_threads"]) for pool in threadpool_info()]


def test_the_child_computes_on_one_thread_per_library():
    # numpy's and scipy's OpenBLAS start a thread per core: beside a simulation on two
    # cores, a child's solves would otherwise take the simulation's core too
    import scipy.linalg  # noqa: F401  (its own OpenBLAS, loaded here and in the child)

    here = thread_pools()
    there = in_background(thread_pools)()
    assert there and {api for api, _ in there} == {api for api, _ in here}
    assert all(threads == 1 for _, threads in there)
    assert thread_pools() == here  # the parent's pools are as they were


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


def test_a_later_child_warms_up_then_computes_on_what_it_is_sent(tmp_path):
    marker = tmp_path / "warm"
    later = InBackgroundLater(child_pid_and_square, warm_up=lambda: marker.write_text("up"))
    later.send(9)
    pid, square = later.wait()
    assert square == 81 and pid != os.getpid() and marker.read_text() == "up"


def test_a_later_childs_error_is_raised_and_an_unsendable_result_computed_here():
    later = InBackgroundLater(fails)
    later.send("bad log")
    with pytest.raises(ValueError, match="bad log"):
        later.wait()
    calls = []
    later = InBackgroundLater(unpicklable)
    later.send(calls)
    assert callable(later.wait()) and calls == [os.getpid()]


def test_a_cancelled_later_child_is_collected():
    later = InBackgroundLater(child_pid_and_square)
    later.cancel()
    with pytest.raises(ChildProcessError):
        os.waitpid(later.pid, os.WNOHANG)


@pytest.mark.parametrize(
    "name,duration_s,figures",
    [
        ("hexarotor_three_phase", 1.0, ("fig4.png",)),
        # the analyses' figures drawn in their child after it handed over their result
        (
            "balancing_one_foot_stable",
            0.5,
            ("stability.png", "forced_response.png", "balancing.png"),
        ),
    ],
)
def test_a_run_draws_its_figures_beside_it_with_the_same_bytes_as_in_line(
    tmp_path, name, duration_s, figures
):
    """The figures a run's forked children write are those ``report`` writes in this
    process (the sweep's path), byte for byte, with the same results."""
    from drake_flight.core.config import load_scenario
    from drake_flight.core.run import run

    summaries = {}
    for background in (True, False):
        scenario = load_scenario(name, [f"run.duration_s={duration_s}"])
        summaries[background] = run(
            scenario=scenario,
            out_dir=tmp_path / str(background),
            progress=False,
            log=lambda *a, **k: None,
            outputs=("figures", "log"),
            background=background,
        )
    for figure in figures:
        png = [(tmp_path / str(b) / figure).read_bytes() for b in (True, False)]
        assert png[0] == png[1], figure
    same = [json.dumps(summaries[b]["results"], sort_keys=True) for b in (True, False)]
    assert same[0] == same[1]  # (as text: a settling time that never came is NaN)


def answers_early_then_works(path, on_result):
    on_result(os.getpid())
    import time

    time.sleep(0.5)  # the figures it draws after its result
    path.write_text("drawn")
    return "ignored: the early result stands"


def test_an_early_result_is_ready_before_the_child_ends_and_join_waits_for_it(tmp_path):
    import time

    marker = tmp_path / "drawn"
    start = time.perf_counter()
    child = in_background(answers_early_then_works, marker, early="on_result")
    pid = child()
    assert pid != os.getpid() and time.perf_counter() - start < 0.4 and not marker.exists()
    child.join()
    assert marker.read_text() == "drawn"
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)


def fails_after_its_result(on_result):
    on_result(1)
    raise ValueError("the figure failed")


def test_an_error_after_an_early_result_is_raised_by_join():
    child = in_background(fails_after_its_result, early="on_result")
    assert child() == 1
    with pytest.raises(ValueError, match="the figure failed"):
        child.join()


def killed_after_its_result(on_result):
    on_result(1)
    os.kill(os.getpid(), 9)


def test_a_child_killed_after_its_early_result_is_reported_by_join():
    child = in_background(killed_after_its_result, early="on_result")
    assert child() == 1
    with pytest.raises(ChildProcessError, match="ended abnormally"):
        child.join()
