"""Cost ratios of the reference runs (printed figures, never pass/fail).

    .venv/bin/python benchmarks/bench_cost_ratios.py [--only hexarotor] [--repeats 3] [--all]
                     [--markdown docs/generated/speed.md] [--quick]

Per run, in calibration workloads (the calibration timed right before each round): the
**simulation cost** (simulation wall s per simulated s, over the calibration's), the
whole run's, the **fixed cost** (the run's seconds outside the simulation, over the
calibration's seconds for its 30 s) and the **plant floor** (the same plant under
constant C++ inputs, no controller) with the run's simulation over it. The calibration
is an all-C++ Drake workload (a free body with six Propellers under a constant command,
discrete plant at 1 kHz, 30 simulated s, best of 3), rebuilt here. Each run is the
command a user types, ``drake-flight run <scenario> [--duration S] --quiet``, in its own
process, its times from its ``summary.json``; beside it, the **simulation alone**: the
same run with nothing beside its simulation (``core.run.run(..., background=False)``,
its analyses and figures after it), over the floor too (on a machine whose second core
shares the first one's resources, the work beside a simulation slows it). Each figure is
the best of ``--repeats`` rounds (calibration, run) with the rounds' range. Before the
rounds each run is made once with an empty kernel cache (a fresh ``NUMBA_CACHE_DIR``:
the first run after installing), and its wall seconds are printed beside the rounds'
best. ``--markdown``
writes both tables for the manual's performance page; ``--all`` then runs the other benchmarks, each
with the calibration beside it; ``--quick`` is a smoke test (tiny horizons, one round).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: (scenario, duration s (None: the scenario's), target simulation cost, target fixed cost)
RUNS = (
    ("hexarotor_three_phase", None, 2, 2),
    ("flying_humanoid_sim1", 10.0, 20, 4),
    ("balancing_one_foot_stable", 10.0, 15, 4),
    ("balancing_two_feet_stable", 10.0, 25, 4),
    ("balancing_two_feet_contact_stable", 10.0, 50, 4),
)


def calibration_body(plant_config):
    """The calibration's free body (1.5 kg) and six tilted Propellers on a plant of
    ``plant_config``: (builder, plant, body, the Propellers' command input port, the hover
    command). ``bench_multirotor`` puts other commands on the same body."""
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.multibody.plant import AddMultibodyPlant, Propeller, PropellerInfo
    from pydrake.multibody.tree import SpatialInertia, UnitInertia
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(plant_config, builder)
    body = plant.AddRigidBody(
        "body", SpatialInertia(1.5, np.zeros(3), UnitInertia(0.05, 0.05, 0.1))
    )
    plant.Finalize()
    infos = []
    for i in range(6):
        a = 2 * np.pi * i / 6
        X = RigidTransform(
            RotationMatrix.MakeXRotation(0.3 * (-1) ** i), [0.5 * np.cos(a), 0.5 * np.sin(a), 0]
        )
        infos.append(PropellerInfo(body.index(), X, 1e-5, 1e-7 * (-1) ** i))
    propellers = builder.AddSystem(Propeller(infos))
    builder.Connect(propellers.get_output_port(), plant.get_applied_spatial_force_input_port())
    builder.Connect(plant.get_body_poses_output_port(), propellers.get_body_poses_input_port())
    return (
        builder,
        plant,
        body,
        propellers.get_command_input_port(),
        np.full(6, 1.5 * 9.81 / 6 / 1e-5),
    )


def best_wall_s(diagram, duration_s, repeats, prepare=lambda context: None):
    """Best wall seconds of ``repeats`` fresh simulations of ``diagram`` for ``duration_s``
    (``prepare(context)`` before each)."""
    from pydrake.systems.analysis import Simulator

    best = np.inf
    for _ in range(repeats):
        simulator = Simulator(diagram)
        prepare(simulator.get_mutable_context())
        simulator.Initialize()
        start = time.perf_counter()
        simulator.AdvanceTo(duration_s)
        best = min(best, time.perf_counter() - start)
    return best


def calibration_wall_s(duration_s=30.0, repeats=3):
    """Wall seconds (best of ``repeats``) of the calibration workload."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import MultibodyPlantConfig
    from pydrake.systems.primitives import ConstantVectorSource

    builder, plant, body, command_input, hover = calibration_body(
        MultibodyPlantConfig(time_step=1e-3)
    )
    command = builder.AddSystem(ConstantVectorSource(hover))
    builder.Connect(command.get_output_port(), command_input)
    diagram = builder.Build()
    return best_wall_s(
        diagram,
        duration_s,
        repeats,
        lambda context: plant.SetFreeBodyPose(
            plant.GetMyMutableContextFromRoot(context), body, RigidTransform([0, 0, 1])
        ),
    )


def run_summary(scenario, duration_s, env=None):
    """summary.json of ``drake-flight run scenario [--duration S] --quiet`` in a fresh
    folder (``env``: the process's environment, default this one's)."""
    exe = Path(sys.executable).with_name("drake-flight")
    extra = [] if duration_s is None else ["--duration", str(duration_s)]
    with tempfile.TemporaryDirectory() as out:
        subprocess.run(
            [str(exe), "run", scenario, *extra, "--quiet", "--out", out],
            check=False,
            capture_output=True,
            env=env,
        )
        return json.loads((Path(out) / "summary.json").read_text())


#: The same run in a child process with nothing beside its simulation
#: (``core.run.run(..., background=False)``: the analyses and figures after it).
ALONE = """
import sys, tempfile
from pathlib import Path
from drake_flight.core.config import load_scenario
from drake_flight.core.run import run
duration = None if sys.argv[2] == "None" else float(sys.argv[2])
with tempfile.TemporaryDirectory() as out:
    run(scenario=load_scenario(sys.argv[1]), out_dir=out, duration_s=duration, progress=False,
        log=lambda *args, **kwargs: None, background=False)
    print((Path(out) / "summary.json").read_text())
"""


def alone_summary(scenario, duration_s):
    """summary.json of the run with nothing beside its simulation (``ALONE``)."""
    out = subprocess.run(
        [sys.executable, "-c", ALONE, scenario, str(duration_s)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out[out.index("{") :])


def cold_run_s(scenario, duration_s):
    """Wall seconds of the run with an empty kernel cache (a fresh ``NUMBA_CACHE_DIR``:
    the first run after installing, when its kernels compile)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        return run_summary(scenario, duration_s, env)["wall_time_s"]


def simulation_s(summary):
    """The wall seconds a run's simulation took, from its ``summary.json`` dict."""
    return summary["simulated_s"] / summary["realtime_factor"]


def floor_wall_per_s(name, duration_s):
    """Wall s per simulated s of the scenario's plant under constant C++ inputs (the
    multirotor's constant command, the balancer's zero torques, the flyer's constant
    thrusts and zero torques), ``duration_s`` long. The multirotor's floor has no ground:
    under its noisy constant command the vehicle tips over and rests on the ground, a
    contact the run has only before take-off (resting there doubles the plant's cost)."""
    from drake_flight.core.config import load_scenario

    overrides = [] if duration_s is None else [f"run.duration_s={duration_s}"]
    scenario = load_scenario(name, overrides)
    if scenario.paper == "multirotor":
        scenario = load_scenario(name, [*overrides, "multirotor.ground=false"])
    sys.path.insert(0, str(Path(__file__).parent))
    if scenario.paper == "multirotor":
        from bench_multirotor import simulate

        result = simulate(scenario, constant_command=True)
        return result.wall_time_s / result.sim_time_s
    if scenario.paper == "balancing":
        from drake_flight.balancing.diagram import build_balancing_diagram
        from drake_flight.core.simulation import simulate_built_robot

        built = build_balancing_diagram(scenario, zero_torque=True)
        result = simulate_built_robot(built, duration_s=scenario.run.duration_s)
        return result.wall_time_s / max(result.sim_time_s, 1e-9)
    from bench_flying_humanoid import floor

    return floor(scenario) / scenario.run.duration_s


def measure(name, duration_s, repeats):
    """The row of one scenario: the first run's wall seconds with an empty kernel cache,
    then best-of-rounds costs and the rounds' ranges (and their warm wall seconds)."""
    cold = cold_run_s(name, duration_s)
    rounds = []  # (calibration s per 30 s, summary, floor s per s, summary alone)
    for _ in range(repeats):
        calibration = calibration_wall_s()
        rounds.append(
            (
                calibration,
                run_summary(name, duration_s),
                floor_wall_per_s(name, duration_s),
                alone_summary(name, duration_s),
            )
        )
    sim = [simulation_s(s) / s["simulated_s"] / (c / 30) for c, s, _, _ in rounds]
    whole = [s["wall_time_s"] / s["simulated_s"] / (c / 30) for c, s, _, _ in rounds]
    fixed = [(s["wall_time_s"] - simulation_s(s)) / c for c, s, _, _ in rounds]
    floor = [f / (c / 30) for c, _, f, _ in rounds]
    alone = [simulation_s(a) / a["simulated_s"] / (c / 30) for c, _, _, a in rounds]
    return {
        "status": ",".join(sorted({s["status"] for _, s, _, _ in rounds})),
        "simulated_s": rounds[0][1]["simulated_s"],
        "calibration_s": min(c for c, _, _, _ in rounds),
        "simulation": sim,
        "whole": whole,
        "fixed": fixed,
        "floor": floor,
        "over_floor": [a / b for a, b in zip(sim, floor)],
        "alone": alone,
        "alone_over_floor": [a / b for a, b in zip(alone, floor)],
        "cold_s": cold,
        "warm_s": min(s["wall_time_s"] for _, s, _, _ in rounds),
    }


def cell(values):
    best = min(values)
    return (
        f"{best:.1f}" if len(values) == 1 else f"{best:.1f} ({min(values):.1f}-{max(values):.1f})"
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", default="", help="run only scenarios containing this")
    parser.add_argument(
        "--repeats", type=int, default=3, help="rounds of (calibration, run) per scenario"
    )
    parser.add_argument("--all", action="store_true", help="also the other benchmarks")
    parser.add_argument("--markdown", type=Path, default=None, help="write the table here")
    parser.add_argument("--quick", action="store_true", help="tiny horizons, one round")
    args = parser.parse_args()
    repeats = 1 if args.quick else args.repeats
    header = (
        "| run | status | simulation cost (target) | whole run | fixed cost (target) "
        "| plant floor | simulation / floor | simulation alone | alone / floor |"
    )
    lines = [header, "|---|---|---|---|---|---|---|---|---|"]
    first_runs = [
        "| run | first run, empty kernel cache (s) | warm run (s) | first over warm (s) |",
        "|---|---|---|---|",
    ]
    print(header)
    for name, duration_s, target_sim, target_fixed in RUNS:
        if args.only not in name:
            continue
        row = measure(name, 0.2 if args.quick else duration_s, repeats)
        label = name if duration_s is None else f"{name} --duration {duration_s:g}"
        line = (
            f"| `{label}` | {row['status']} | {cell(row['simulation'])} (<= {target_sim}) "
            f"| {cell(row['whole'])} | {cell(row['fixed'])} (<= {target_fixed}) "
            f"| {cell(row['floor'])} | {cell(row['over_floor'])} "
            f"| {cell(row['alone'])} | {cell(row['alone_over_floor'])} |"
        )
        lines.append(line)
        print(line, flush=True)
        first_runs.append(
            f"| `{label}` | {row['cold_s']:.1f} | {row['warm_s']:.1f} "
            f"| {row['cold_s'] - row['warm_s']:.1f} |"
        )
    calibration = calibration_wall_s()
    note = (
        f"\nCalibration: {calibration:.3f} s per 30 s on this machine in this run "
        f"(real-time factor {30 / calibration:.0f}); best of {repeats} rounds, the rounds' "
        "range in brackets. The first run (before the rounds) has an empty kernel cache, as the "
        "first run after installing; warm: the rounds' best whole run. Simulation alone: the "
        "same run with nothing beside its simulation (its analyses and figures after it)."
    )
    print(note)
    print("\n" + "\n".join(first_runs))
    if args.markdown is not None:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(
            "<!-- written by benchmarks/bench_cost_ratios.py --markdown; do not edit -->\n"
            + "\n".join(lines)
            + "\n"
            + note
            + "\n\n"
            + "\n".join(first_runs)
            + "\n"
        )
    if args.all:
        here = Path(__file__).parent
        for script in (
            "bench_multirotor.py",
            "bench_flying_humanoid.py",
            "bench_balancing.py",
            "bench_jit.py",
            "bench_sweep.py",
        ):
            print(f"\n== {script} (calibration {calibration_wall_s():.3f} s per 30 s)", flush=True)
            extra = ["--quick"] if args.quick else []
            subprocess.run([sys.executable, str(here / script), *extra], check=False)


if __name__ == "__main__":
    main()
