"""A fourth paper is one new package plus one registration: the toy point-mass paper of
``toy_paper.py`` (not part of drake_flight) runs through ``drake-flight run`` and
``drake-flight sweep``, and its closed loop converges."""

import csv
import json
import os
import subprocess
import sys

import pytest
from cli_process import cli as run_cli
from paths import ROOT

from drake_flight.core.registry import papers

TESTS = ROOT / "tests" / "support"


def cli(*args, cwd):
    env = {
        "DRAKE_FLIGHT_PAPERS": "toy_paper",
        "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
    }
    return run_cli(*args, cwd=cwd, env=env)


@pytest.fixture
def toy_scenario(tmp_path):
    path = tmp_path / "toy.yaml"
    path.write_text(
        "description: point mass to 1 m\nrun: {duration_s: 8.0}\n"
        "point_mass: {k_p: 4.0, k_d: 4.0, reference_m: 1.0}\n"
    )
    return path


def test_the_shipped_papers_are_registered_through_entry_points():
    assert {"multirotor", "flying_humanoid", "balancing"} <= set(papers())


def test_toy_paper_runs_through_the_cli(tmp_path, toy_scenario):
    proc = cli("run", str(toy_scenario), "--out", str(tmp_path / "run"), "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["paper"] == "point_mass" and summary["status"] == "ok"
    # critically damped, omega = 2 rad/s: (1 + 2 t) e^(-2 t) after 8 s is 2e-6 m
    assert summary["results"]["final_error_m"] < 1e-3
    assert {"log.npz", "toy.txt", "replay.html"} <= {p.name for p in (tmp_path / "run").iterdir()}
    bad = cli("run", str(toy_scenario), "--set", "point_mass.k_p=-1", "--quiet", cwd=tmp_path)
    assert bad.returncode == 2 and "point_mass.k_p" in bad.stderr


def test_toy_paper_sweeps(tmp_path, toy_scenario):
    proc = cli(
        "sweep",
        str(toy_scenario),
        "--grid",
        "point_mass.k_d=1,4",
        "--set",
        "run.duration_s=4",
        "--workers",
        "1",
        "--out",
        str(tmp_path / "sw"),
        "--quiet",
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    with open(tmp_path / "sw" / "results.csv") as f:
        rows = {row["point_mass.k_d"]: row for row in csv.DictReader(f)}
    assert set(rows) == {"1", "4"} and all(r["status"] == "ok" for r in rows.values())
    # the critically damped run is closer after 4 s than the under-damped one
    assert float(rows["4"]["final_error_m"]) < float(rows["1"]["final_error_m"])


def test_unregistered_section_is_a_clear_error(tmp_path, toy_scenario):
    proc = subprocess.run(
        [sys.executable, "-m", "drake_flight.cli", "run", str(toy_scenario), "--quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env={k: v for k, v in os.environ.items() if k != "DRAKE_FLIGHT_PAPERS"},
    )
    assert proc.returncode == 2
    assert "point_mass" in proc.stderr and "multirotor" in proc.stderr
