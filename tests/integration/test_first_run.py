"""A paper's kernels are compiled (or loaded) when its diagram is built, for the argument
types its simulation then uses: no kernel gains a signature (compiled, or loaded from the
cache) inside the simulation, where a first run's compile would stall the run (and spoil
its timing). Each case runs in a fresh process, so that no earlier test has loaded a
signature for it."""

import json
import subprocess
import sys

import pytest

CHILD = """
import importlib, json, sys
from numba.core.registry import CPUDispatcher
from drake_flight.core.config import load_scenario
from drake_flight.core.registry import get_paper

modules = ["drake_flight.core.kernels", "drake_flight.core.osqp"] + [
    f"drake_flight.{paper}.kernels" for paper in ("multirotor", "flying_humanoid", "balancing")
]
kernels = {
    name: value
    for module in modules
    for name, value in vars(importlib.import_module(module)).items()
    if isinstance(value, CPUDispatcher)
}
scenario = load_scenario(sys.argv[1])
built_with = {}
get_paper(scenario.paper).simulate(
    scenario=scenario,
    duration_s=0.05,
    on_built=lambda built: built_with.update({n: len(k.signatures) for n, k in kernels.items()}),
)
new = {n: len(k.signatures) - built_with[n] for n, k in kernels.items()}
print(json.dumps(sorted(n for n, extra in new.items() if extra)))
"""


@pytest.mark.parametrize(
    "name",
    [
        "hexarotor_three_phase",
        "flying_humanoid_sim1",
        "balancing_one_foot_stable",
        "balancing_two_feet_stable",
        "balancing_two_feet_contact_stable",
        "balancing_one_foot_authors",
    ],
)
def test_no_kernel_is_first_used_inside_the_simulation(name):
    out = subprocess.run(
        [sys.executable, "-c", CHILD, name], capture_output=True, text=True, check=True
    ).stdout
    assert json.loads(out.strip().splitlines()[-1]) == []
