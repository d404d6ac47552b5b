"""Speed of the momentum balancer (Nava et al. 2016), printed figures, never pass/fail.

    .venv/bin/python benchmarks/bench_balancing.py [--duration 5]

Prints, in one run: the balancer tick (one MomentumBalancer update through Drake) for one
foot (closed form) and two feet (QP (16)-(19)), median and p99 in us (issue #11's targets:
80 / 200 us), split into the plant evaluations (``plant_terms``) and the compiled
kernel; the real-time factors of the one-foot rigid and two-feet contact scenarios with,
on two feet, how many ticks needed OSQP (the others take the exact equality-constrained
optimum), its iterations and us per solve; the split of each run's wall time into the
balancer and everything else, read against the floor: the same plants with constant C++
zero torques (the robot collapses; a rough figure); and the bound a Python controller
of this kind meets on the rigid setups: the floor with, in the controller slot, a Python
block that only reads its state every tick, and one that also asks the balancer's model
for what a tick needs (``BalancingModel.plant_terms``: M, h, the feet's Jacobians, bias
accelerations and poses), both putting out zero torques, against the floor and the
paper's balancer (best of 3, interleaved). ``--quick``: a tiny
horizon (the suite runs it so that it cannot rot). Cost ratios: ``bench_cost_ratios.py``.
"""

import argparse
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import LeafSystem

from drake_flight.balancing.diagram import build_balancing_diagram
from drake_flight.balancing.model import BalancingModel
from drake_flight.core.config import load_scenario
from drake_flight.core.simulation import simulate_built_robot, simulate_scenario


class ModelEvaluationsOnly(LeafSystem):
    """A controller for the balancing slot that evaluates, every ``period_s``, what the
    balancer's tick asks the model for (``BalancingModel.plant_terms`` at the state input)
    and puts out zero torques: the Drake work and the Python dispatch of a tick, no law."""

    def __init__(self, setup):
        super().__init__()
        robot = setup.resolved.robot
        self.model = BalancingModel(robot.plant, robot.instance, robot.config)
        self.feet = list(setup.scenario.section.feet)
        self.scratch = self.model.new_scratch()
        self._state = self.DeclareVectorInputPort("state", self.model.nq + self.model.nv)
        self.DeclareVectorInputPort("com_reference", 9)
        n = len(robot.config.joint_names())
        tau = self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(setup.period_s, 0.0, self._update)
        self.DeclareStateOutputPort("joint_torque", tau)

    def _update(self, context, state):
        self.model.plant_terms(self._state.Eval(context), self.feet, scratch=self.scratch)


class StateReadOnly(ModelEvaluationsOnly):
    """``ModelEvaluationsOnly`` without the model: every ``period_s`` it reads its state
    input (as any controller must; on the rigid setups the welded robot's floating state
    is worked out for it) and puts out zero torques: the Python dispatch of a tick."""

    def _update(self, context, state):
        self._state.Eval(context)


def evaluations_bound(name, duration_s, rounds=3):
    """(floor, floor with ``StateReadOnly``, with ``ModelEvaluationsOnly``, the paper's
    run) wall seconds, each the best of ``rounds`` interleaved simulations of
    ``duration_s``."""
    scenario = load_scenario(name, [f"run.duration_s={duration_s}"])
    builds = (
        build_balancing_diagram(scenario, zero_torque=True),
        build_balancing_diagram(scenario, controller=StateReadOnly),
        build_balancing_diagram(scenario, controller=ModelEvaluationsOnly),
        build_balancing_diagram(scenario),
    )
    best = [np.inf] * len(builds)
    for _ in range(rounds):
        for i, built in enumerate(builds):
            result = simulate_built_robot(built, duration_s=duration_s)
            best[i] = min(best[i], result.wall_time_s)
    return best


def ticks(built, samples=50, repeats=5, until_s=0.5):
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.plant.SetPositionsAndVelocities(
        built.plant.GetMyMutableContextFromRoot(context), built.model_instance, built.initial_state
    )
    sub = built.controller.GetMyContextFromRoot(context)
    out = []
    for t in np.linspace(0.01, until_s, samples):
        simulator.AdvanceTo(t)
        for i in range(repeats):
            context.SetTime(t + 1e-9 * (i + 1))
            start = time.perf_counter()
            built.controller.EvalUniquePeriodicDiscreteUpdate(sub)
            out.append(time.perf_counter() - start)
        context.SetTime(t)
    return np.array(out) * 1e6


class TimedSolver:
    """Wraps a solver: records (seconds, OSQP iterations) of every ``Solve``."""

    def __init__(self, solver):
        self.solver, self.records = solver, []

    def Solve(self, *args):
        start = time.perf_counter()
        result = self.solver.Solve(*args)
        self.records.append((time.perf_counter() - start, result.get_solver_details().iter))
        return result


def split(built, repeats=200):
    """(plant_terms us, kernel-and-rest us) of one offline tick at the initial state."""
    c = built.controller
    x = built.model_state
    workspace = c.new_workspace()
    ref = np.concatenate([c.model.compute(x, []).com, np.zeros(6)])
    integral = np.zeros(3)  # as the update hands it (a slice of its state group's copy)
    start = time.perf_counter()
    for _ in range(repeats):
        c.model.plant_terms(x, c.feet, scratch=workspace.plant)
    plant = (time.perf_counter() - start) / repeats
    start = time.perf_counter()
    for _ in range(repeats):
        c.tick(x, ref, integral, workspace=workspace)
    return plant * 1e6, ((time.perf_counter() - start) / repeats - plant) * 1e6


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--quick", action="store_true", help="a tiny horizon (a smoke test)")
    args = parser.parse_args()
    duration = 0.05 if args.quick else args.duration
    samples, repeats = (3, 2) if args.quick else (50, 200)
    for name in ("balancing_one_foot_stable", "balancing_two_feet_stable"):
        built = build_balancing_diagram(load_scenario(name))
        us = ticks(built, samples=samples, until_s=0.05 if args.quick else 0.5)
        plant_us, rest_us = split(built, repeats=repeats)
        print(
            f"{name} tick: median {np.median(us):.0f} us, p99 {np.percentile(us, 99):.0f} us"
            f" (offline: plant_terms {plant_us:.0f} us + kernel and the rest {rest_us:.0f} us)"
        )
    for name in ("balancing_one_foot_stable", "balancing_two_feet_stable"):
        floor, dispatch, evaluations, run = evaluations_bound(
            name, duration, rounds=1 if args.quick else 3
        )
        print(
            f"{name}, {duration:g} s: floor {floor:.3f} s, with a Python tick that reads its "
            f"state alone {dispatch:.3f} s ({dispatch / floor:.2f} x), with the model "
            f"evaluations {evaluations:.3f} s ({evaluations / floor:.2f} x), the balancer's "
            f"run {run:.3f} s ({run / floor:.2f} x)"
        )
    for name in ("balancing_one_foot_stable", "balancing_two_feet_contact_stable"):
        scenario = load_scenario(name, [f"run.duration_s={duration}"])
        built = build_balancing_diagram(scenario)
        solver = None
        if len(built.controller.feet) == 2:
            solver = built.controller.osqp = TimedSolver(built.controller.osqp)
        result = simulate_scenario(built, scenario, lambda logs: logs)
        note = "" if result.failure is None else f" (stopped at {result.failure.time:.2f} s)"
        print(
            f"{name}: {result.sim_time_s:.2f} s simulated in {result.wall_time_s:.2f} s, "
            f"real-time factor {result.realtime_factor:.2f}{note}"
        )
        if solver is not None:
            ticks_run = int(round(result.sim_time_s / built.controller.period_s))
            if solver.records:
                seconds, iterations = np.array(solver.records).T
                print(
                    f"  OSQP on {len(seconds)} of {ticks_run} ticks: median "
                    f"{np.median(iterations):.0f} iterations, {np.median(seconds) * 1e6:.0f} us "
                    f"per solve (p99 {np.percentile(seconds, 99) * 1e6:.0f} us)"
                )
            else:
                print(f"  OSQP on 0 of {ticks_run} ticks")
        built = build_balancing_diagram(scenario, zero_torque=True)
        simulator = Simulator(built.diagram)
        context = simulator.get_mutable_context()
        built.plant.SetPositionsAndVelocities(
            built.plant.GetMyMutableContextFromRoot(context),
            built.model_instance,
            built.initial_state,
        )
        start = time.perf_counter()
        try:
            simulator.AdvanceTo(result.sim_time_s)
        except RuntimeError:  # the unactuated robot may collapse in the contact setup
            pass
        wall = time.perf_counter() - start
        us_per_ms = 1e3 / result.sim_time_s
        print(
            f"  floor (same plant, constant C++ zero torques): {context.get_time():.2f} s "
            f"in {wall:.2f} s, real-time factor {context.get_time() / wall:.1f}; per "
            f"simulated ms the run {result.wall_time_s * us_per_ms:.0f} us, the floor "
            f"{wall * us_per_ms:.0f} us"
        )


if __name__ == "__main__":
    main()
