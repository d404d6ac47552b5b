"""Speed of the zero-moment multirotor experiment (printed figures, never pass/fail).

    .venv/bin/python benchmarks/bench_multirotor.py [--repeats 3]

Prints, in one run on this machine:
  - the controller tick (one ZeroMomentController discrete update through Drake's
    ``EvalUniquePeriodicDiscreteUpdate``: input evaluation, the law, the state writes)
    median and p99 in microseconds, over states sampled along the experiment;
  - wall time and real-time factor of the 30 s three-phase experiment with every
    non-ideality (no Meshcat);
  - the floor: the same diagram with the controller replaced by a constant-command C++
    source (with its noisy hover command the vehicle tips over and rests on the ground,
    so contact dominates it), and the same floor without the ground;
  - the least any Python controller at the paper's 500 Hz can add: the calibration's
    free body with six Propellers on a 2 ms plant, driven by a constant C++ source, by a
    Python LeafSystem whose periodic update does nothing, and by one that reads the
    plant's state and writes six rotor commands (one input evaluation, one state write:
    our controller reads five inputs and writes three states), each beside the
    calibration (``bench_cost_ratios``), so that the multirotor's simulation cost has a
    lower bound: the floor without the ground plus that Python tick;
  - the least a run's fixed cost can be, in a fresh process: the diagram's build (numba's
    first kernel load in it) and the Fig. 4 that ``report`` draws from the 30-s logs
    (matplotlib imported beforehand, as the run's drawer does during the simulation):
    neither can overlap the simulation, which needs the one and feeds the other.
"""

import argparse
import time

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from drake_flight.core.config import load_scenario
from drake_flight.core.simulation import run_simulator
from drake_flight.multirotor.diagram import build_multirotor_diagram, set_initial_conditions


def simulate(scenario, constant_command=False):
    built = build_multirotor_diagram(scenario, constant_command=constant_command)
    result = run_simulator(
        diagram=built.diagram,
        loggers=built.loggers,
        set_initial_conditions=lambda c: set_initial_conditions(built, c),
        duration_s=scenario.run.duration_s,
        random_seed=scenario.run.random_seed,
    )
    return result


def controller_ticks(scenario, samples=200, repeats=20):
    """Time one discrete update of the controller at states along the experiment."""
    from pydrake.systems.analysis import Simulator

    built = build_multirotor_diagram(scenario)
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.diagram.SetRandomContext(context, RandomGenerator(0))
    set_initial_conditions(built, context)
    controller = built.controller
    times = []
    for t in np.linspace(0.1, scenario.run.duration_s, samples):
        simulator.AdvanceTo(t)
        sub = controller.GetMyContextFromRoot(context)
        for i in range(repeats):
            # Drake caches the update per context; a new time makes it compute again.
            context.SetTime(t + 1e-9 * (i + 1))
            start = time.perf_counter()
            controller.EvalUniquePeriodicDiscreteUpdate(sub)
            times.append(time.perf_counter() - start)
        context.SetTime(t)
    return np.array(times) * 1e6


class _PythonTick(LeafSystem):
    """Six rotor commands (discrete state) from a Python periodic update that does
    nothing (``reads=False``) or reads the state input and writes the hover command."""

    def __init__(self, period_s, hover, reads):
        super().__init__()
        self._u = self.DeclareDiscreteState(hover)
        self._state = self.DeclareVectorInputPort("state", 13)
        self.DeclareStateOutputPort("command", self._u)

        def update(context, discrete_state):
            self._state.Eval(context)
            discrete_state.set_value(self._u, hover)

        self.DeclarePeriodicDiscreteUpdateEvent(
            period_s, 0.0, update if reads else (lambda context, discrete_state: None)
        )


def python_tick_bound_ms(kind, *, period_s=0.002, duration_s=10.0, repeats=3):
    """Wall ms per simulated s of the calibration's free body and six Propellers
    (``bench_cost_ratios.calibration_body``) on a ``period_s`` SAP plant, commanded by
    ``kind``: "constant" (C++), "python_noop" or "python_read_write" (a ``_PythonTick`` at
    ``period_s``); best of ``repeats``."""
    from bench_cost_ratios import best_wall_s, calibration_body

    builder, plant, _, command_input, hover = calibration_body(
        MultibodyPlantConfig(time_step=period_s, discrete_contact_approximation="sap")
    )
    if kind == "constant":
        command = builder.AddSystem(ConstantVectorSource(hover))
    else:
        command = builder.AddSystem(_PythonTick(period_s, hover, kind == "python_read_write"))
        builder.Connect(plant.get_state_output_port(), command.get_input_port())
    builder.Connect(command.get_output_port(), command_input)
    return 1e3 * best_wall_s(builder.Build(), duration_s, repeats) / duration_s


def print_python_tick_bound(no_ground_floor_ms, duration_s, repeats):
    """The lower bound on the multirotor's simulation cost (module docstring)."""
    from bench_cost_ratios import calibration_wall_s

    unit_ms = 1e3 * calibration_wall_s() / 30  # the calibration's ms per simulated s
    costs = {
        kind: python_tick_bound_ms(kind, duration_s=duration_s, repeats=repeats)
        for kind in ("constant", "python_noop", "python_read_write")
    }
    for kind, ms in costs.items():
        print(f"free body, 2 ms plant, {kind} command: {ms:.1f} ms per simulated s")
    tick = costs["python_read_write"] - costs["constant"]
    bound = no_ground_floor_ms + tick
    print(
        f"bound: the floor without the ground {no_ground_floor_ms:.1f} + a Python tick "
        f"{tick:.1f} = {bound:.1f} ms per simulated s = simulation cost {bound / unit_ms:.2f} "
        f"(calibration {unit_ms:.2f} ms per simulated s)"
    )


def fixed_cost_floor_s(duration_s=None):
    """(build s, Fig. 4 s) of the three-phase run in a fresh process (module docstring)."""
    import subprocess
    import sys

    code = f"""
import tempfile, time
from drake_flight.core.config import load_scenario
from drake_flight.multirotor import report
from drake_flight.multirotor.diagram import simulate_multirotor
overrides = [] if {duration_s!r} is None else ["run.duration_s={duration_s}"]
scenario = load_scenario("hexarotor_three_phase", overrides)
built_at, start = [], time.perf_counter()
result = simulate_multirotor(
    scenario=scenario, on_built=lambda built: built_at.append(time.perf_counter()))
build = built_at[0] - start
import matplotlib.pyplot
with tempfile.TemporaryDirectory() as out:
    start = time.perf_counter()
    report.report(result, scenario, out)
    print(build, time.perf_counter() - start)
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    build, draw = map(float, done.stdout.split()[-2:])
    return build, draw


def print_fixed_cost_floor(duration_s, repeats):
    """The least fixed cost of a run (module docstring), best of ``repeats``."""
    from bench_cost_ratios import calibration_wall_s

    calibration = calibration_wall_s()
    build, draw = (min(v) for v in zip(*(fixed_cost_floor_s(duration_s) for _ in range(repeats))))
    print(
        f"fixed-cost floor: build {build:.2f} s (numba's first kernel load in it) + Fig. 4 "
        f"from the logs {draw:.2f} s = {build + draw:.2f} s = fixed cost "
        f"{(build + draw) / calibration:.2f} (calibration {calibration:.3f} s per 30 s)"
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="simulations per figure")
    parser.add_argument("--quick", action="store_true", help="a tiny horizon (a smoke test)")
    args = parser.parse_args()
    short = ["run.duration_s=0.2"] if args.quick else []
    if args.quick:
        args.repeats = 1
    scenario = load_scenario("hexarotor_three_phase", short)
    ticks = controller_ticks(scenario, samples=3 if args.quick else 200)
    print(
        f"controller tick: median {np.median(ticks):.1f} us, p99 "
        f"{np.percentile(ticks, 99):.1f} us ({len(ticks)} ticks)"
    )
    no_ground = load_scenario("hexarotor_three_phase", ["multirotor.ground=false", *short])
    floors = {}
    for label, s, constant in [
        ("full experiment", scenario, False),
        ("floor (same diagram, constant C++ command)", scenario, True),
        ("floor without the ground (the vehicle never touches it)", no_ground, True),
    ]:
        walls = []
        for _ in range(args.repeats):
            result = simulate(s, constant_command=constant)
            walls.append(result.wall_time_s)
        wall = min(walls)
        floors[label] = 1e3 * wall / s.run.duration_s
        print(
            f"{label}: {scenario.run.duration_s:.0f} s simulated in {wall:.3f} s wall "
            f"(best of {args.repeats}), real-time factor {scenario.run.duration_s / wall:.1f}"
        )

    print_python_tick_bound(
        floors["floor without the ground (the vehicle never touches it)"],
        duration_s=0.2 if args.quick else 10.0,
        repeats=args.repeats,
    )
    print_fixed_cost_floor(0.2 if args.quick else None, args.repeats)


if __name__ == "__main__":
    main()
