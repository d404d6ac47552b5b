"""Speed of the momentum balancer (Nava et al. 2016), printed figures, never pass/fail.

    .venv/bin/python benchmarks/bench_balancing.py [--duration 5]

Prints, in one run: the balancer tick (one MomentumBalancer update through Drake) for one
foot (closed form) and two feet (QP (16)-(19)), median and p99 in us; the real-time
factors of the one-foot rigid and two-feet contact scenarios (targets on the 2-core
reference machine: ticks <= 120 / 300 us, real-time factors >= 4 / 2); and the floor: the
same plants with constant C++ zero torques.
"""

import argparse
import time

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_flight.balancing.diagram import build_balancing_diagram, simulate_balancing
from drake_flight.core.config import load_scenario


def ticks(built, samples=50, repeats=5):
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.plant.SetPositionsAndVelocities(
        built.plant.GetMyMutableContextFromRoot(context), built.model_instance,
        built.initial_state)
    sub = built.controller.GetMyContextFromRoot(context)
    out = []
    for t in np.linspace(0.01, 0.5, samples):
        simulator.AdvanceTo(t)
        for i in range(repeats):
            context.SetTime(t + 1e-9 * (i + 1))
            start = time.perf_counter()
            built.controller.EvalUniquePeriodicDiscreteUpdate(sub)
            out.append(time.perf_counter() - start)
        context.SetTime(t)
    return np.array(out) * 1e6


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=5.0)
    args = parser.parse_args()
    for name in ("balancing_one_foot_stable", "balancing_two_feet_stable"):
        built = build_balancing_diagram(load_scenario(name))
        us = ticks(built)
        print(f"{name} tick: median {np.median(us):.0f} us, p99 {np.percentile(us, 99):.0f} us")
    for name in ("balancing_one_foot_stable", "balancing_two_feet_contact_stable"):
        scenario = load_scenario(name, [f"run.duration_s={args.duration}"])
        result = simulate_balancing(scenario=scenario)
        note = "" if result.failure is None else f" (stopped at {result.failure.time:.2f} s)"
        print(f"{name}: {result.sim_time_s:.2f} s simulated in {result.wall_time_s:.2f} s, "
              f"real-time factor {result.realtime_factor:.2f}{note}")
        built = build_balancing_diagram(scenario, zero_torque=True)
        simulator = Simulator(built.diagram)
        context = simulator.get_mutable_context()
        built.plant.SetPositionsAndVelocities(
            built.plant.GetMyMutableContextFromRoot(context), built.model_instance,
            built.initial_state)
        start = time.perf_counter()
        try:
            simulator.AdvanceTo(result.sim_time_s)
        except RuntimeError:  # the unactuated robot may collapse in the contact setup
            pass
        wall = time.perf_counter() - start
        print(f"  floor (same plant, constant C++ zero torques): {context.get_time():.2f} s "
              f"in {wall:.2f} s, real-time factor {context.get_time() / wall:.1f}")

if __name__ == "__main__":
    main()
