"""Sweep throughput: runs per second with 1 and 2 local Dask workers (printed figures).

    .venv/bin/python benchmarks/bench_sweep.py

The sweep is the hexarotor attitude grid of Fig. 5 (nine initial attitudes, 15 s each,
every non-ideality on) expressed as a ``--grid`` over ``initial_rpy_rad``, once with lean
points (each writes its log and summary: a sweep's default) and once with full points
(figure and replay too). One worker runs the points in this process; two start a local
cluster (its start-up is in the wall time). With lean points it also prints what the
points' simulations alone take (their summaries' simulation times): no sweep of these
points can be faster with one worker. ``--quick``: two points of 0.2 s (a smoke test).
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

from bench_cost_ratios import simulation_s

from drake_flight.core.config import load_scenario
from drake_flight.core.sweep import sweep


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a tiny sweep (a smoke test)")
    args = parser.parse_args()
    grid_scenario = load_scenario("hexarotor_attitude_grid")
    attitudes = grid_scenario.section.initial_attitude_grid_rpy_rad
    grid = {"multirotor.initial_rpy_rad": attitudes[:2] if args.quick else attitudes}
    overrides = ["multirotor.initial_attitude_grid_rpy_rad=[]"]
    if args.quick:
        overrides.append("run.duration_s=0.2")
    for outputs in (("log",), ("figures", "replay", "log")):
        rates = {}
        for workers in (1,) if args.quick else (1, 2):
            with tempfile.TemporaryDirectory() as out:
                start = time.perf_counter()
                rows = sweep(
                    scenario="hexarotor_attitude_grid",
                    grid=grid,
                    out_dir=out,
                    workers=workers,
                    overrides=overrides,
                    progress=False,
                    outputs=outputs,
                )
                wall = time.perf_counter() - start
                simulations_s = sum(
                    simulation_s(
                        json.loads((Path(out, "runs", r["run_id"], "summary.json")).read_text())
                    )
                    for r in rows
                )
            ok = sum(r["status"] == "ok" for r in rows)
            rates[workers] = len(rows) / wall
            where = "in this process" if workers == 1 else "cluster start-up included"
            print(
                f"points writing {','.join(outputs)}, {workers} worker(s): {len(rows)} runs "
                f"({ok} ok) in {wall:.1f} s wall, {rates[workers]:.2f} runs/s ({where})"
            )
            if workers == 1 and outputs == ("log",):
                print(
                    f"  the points' simulations alone: {simulations_s:.1f} s, at most "
                    f"{len(rows) / simulations_s:.2f} runs/s with one worker"
                )
        if 2 in rates:
            print(f"  speed-up with 2 workers: {rates[2] / rates[1]:.2f}x")


if __name__ == "__main__":
    main()
