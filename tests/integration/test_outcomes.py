"""Honest run outcomes: each status with its time and cause and exit code, Ctrl-C keeps
the partial run, a run folder never keeps another run's files, --quiet is quiet."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from drake_flight.cli import main

HOVER = [
    "--set",
    "multirotor.ground=false",
    "--set",
    "multirotor.initial_position_m=[0,0,1]",
    "--set",
    "multirotor.controller.initial_force_fraction=1.0",
]


def summary(folder):
    return json.loads((folder / "summary.json").read_text())


@pytest.mark.parametrize(
    "argv,status,cause",
    [
        (
            [
                "flying_humanoid_sim1",
                "--duration",
                "2",
                "--set",
                "flying_humanoid.controller.gains.k_p=[1e6, 1e6, 1e6, 50, 50, 50]",
            ],
            "tracking_lost",
            "tracking error",
        ),
        (
            [
                "hexarotor_three_phase_ideal",
                "--duration",
                "2",
                *HOVER,
                "--set",
                "multirotor.initial_rpy_rad=[3.14159, 0, 0]",
            ],
            "tracking_lost",
            "tilt",
        ),
        (
            [
                "balancing_two_feet_stable",
                "--duration",
                "1",
                "--set",
                "balancing.contact.friction_coefficient=0.000001",
                "--set",
                "balancing.contact.max_qp_failure_ticks=10",
            ],
            "qp_failed",
            "infeasible constraint set",
        ),
        (
            [
                "hexarotor_three_phase_ideal",
                "--duration",
                "5",
                "--set",
                "multirotor.ground=false",
                "--set",
                "multirotor.initial_position_m=[0,0,999.8]",
                "--set",
                "multirotor.controller.initial_force_fraction=1.0",
                "--set",
                "multirotor.phases=[{start_s: 0, reference_position_m: [0, 0, 1001]}]",
            ],
            "diverged",
            "more than 1000 m from the origin",
        ),
    ],
)
def test_statuses_and_exit_codes(tmp_path, capsys, argv, status, cause):
    out = tmp_path / "run"
    assert main(["run", *argv, "--out", str(out), "--quiet"]) == 1
    s = summary(out)
    assert s["status"] == status and cause in s["failure"]["cause"], s["failure"]
    assert s["failure"]["time_s"] < s["configuration"]["run"]["duration_s"] + 1e-9
    assert (out / "log.npz").exists()  # what was logged is kept
    assert status in capsys.readouterr().err
    if status == "qp_failed":  # the last wrenches held for 10 ticks, the 11th stops it
        period = s["configuration"]["balancing"]["controller_period_s"]
        assert s["failure"]["time_s"] == pytest.approx(10 * period, abs=1e-9)
        assert "11 ticks in a row" in s["failure"]["cause"] and s["results"]["qp_failures"] == 10


def test_a_joint_held_at_its_limit_loses_tracking_after_the_limit_and_stops(tmp_path):
    """The right elbow starts at its upper limit (-0.262 rad, within the 1 mrad margin)
    and q_j^d = q_j(0) holds it there: tracking is lost once it has been there for
    run.limits.max_at_joint_limit_s (1 s by default; 0.5 s here), and the run stops at the
    next check (every 0.5 s) instead of simulating its 10 s. Over a 1 ms plant: over the
    default 2 ms one the elbow sags up to 5 mrad off its stop between 0.11 and 1.16 s
    (beyond the detector's 1 mrad margin), so the same stop comes at 1.66 s."""
    out = tmp_path / "run"
    argv = [
        "run",
        "balancing_one_foot_kick_stable",
        "--set",
        "balancing.initial_joint_velocities_rad_s={}",
        "--set",
        "balancing.initial_joint_positions_rad={r_elbow: -0.2625, l_knee: 0.2, "
        "l_hip_pitch: -0.1, l_ankle_pitch: -0.1, r_hip_pitch: -0.3, r_knee: 0.4}",
        "--set",
        "run.limits.max_at_joint_limit_s=0.5",
        "--set",
        "run.plant.time_step=0.001",
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(argv) == 1
    s = summary(out)
    assert s["status"] == "tracking_lost"
    assert "a joint at its position limit" in s["failure"]["cause"]
    assert 0.5 < s["failure"]["time_s"] < 0.7  # the elbow reaches its stop at 0.11 s
    assert s["simulated_s"] <= 1.0 + 1e-9 and s["results"]["joint_limit_samples"] > 50


def test_the_balancers_checks_during_a_run_read_the_signals_of_the_finished_run():
    """The tracking checks made inside the simulation loop get a subset of the balancing
    signals (``monitor_signals``: no sole motion); the paper's ``tracking`` finds the same
    CoM error, tilt, saturated and at-limit samples on it as on the finished run's full
    signals (a run with the right elbow at its limit and torques at their effort limits)."""
    from types import SimpleNamespace

    from drake_flight.balancing.diagram import balancing_signals, build_balancing_diagram
    from drake_flight.balancing.report import tracking
    from drake_flight.core.config import load_scenario
    from drake_flight.core.simulation import simulate_built_robot
    from drake_flight.humanoid.signals import humanoid_signals

    scenario = load_scenario(
        "balancing_one_foot_kick_stable",
        [
            "balancing.initial_joint_positions_rad={r_elbow: -0.2625, l_knee: 0.2}",
            "balancing.joint_torque_limit_N_m=2.0",
        ],
    )
    built = build_balancing_diagram(scenario)
    raw = simulate_built_robot(built, duration_s=0.3).logs
    subset = tracking(
        SimpleNamespace(logs=humanoid_signals(raw, built.model)[0], built=built), scenario
    )
    full = tracking(SimpleNamespace(logs=balancing_signals(raw, built), built=built), scenario)
    assert subset.keys() == full.keys()
    for name in full:
        np.testing.assert_array_equal(subset[name], full[name], err_msg=name)
    assert full["saturated"].any() and full["at_joint_limit"].any()


def test_ctrl_c_stops_cleanly_and_keeps_the_partial_run(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "drake_flight.cli",
            "run",
            "hexarotor_three_phase",
            "--duration",
            "300",
            "--out",
            str(out),
            "--quiet",
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not (out / "summary.json").exists() and time.monotonic() < deadline:
        time.sleep(0.2)
        if out.exists() and proc.poll() is None:
            time.sleep(3.0)  # well into the simulation
            proc.send_signal(signal.SIGINT)
            break
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    s = summary(out)
    assert s["status"] == "interrupted" and "Ctrl-C" in s["failure"]["cause"]
    with np.load(out / "log.npz") as log:
        assert 0.5 < log["time"][-1] < 300
    assert (out / "replay.html").exists() and (out / "fig4.png").exists()


def test_a_run_folder_never_keeps_another_runs_files(tmp_path):
    out = tmp_path / "run"
    assert (
        main(
            ["run", "hexarotor_three_phase_ideal", "--duration", "1", "--out", str(out), "--quiet"]
        )
        == 0
    )
    (out / "my_notes.txt").write_text("kept: not a run's file")
    assert (
        main(
            ["run", "balancing_one_foot_stable", "--duration", "0.5", "--out", str(out), "--quiet"]
        )
        == 0
    )
    names = {p.name for p in out.iterdir() if not p.name.startswith(".")}
    assert "fig4.png" not in names  # the hexarotor's figure is gone
    assert {"balancing.png", "stability.png", "log.npz", "my_notes.txt"} <= names
    assert summary(out)["scenario"] == "balancing_one_foot_stable"
    assert set(summary(out)["files"]) == names - {"my_notes.txt"}


def test_quiet_is_quiet(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "drake_flight.cli",
            "run",
            "hexarotor_three_phase_ideal",
            "--duration",
            "0.5",
            "--out",
            str(tmp_path / "r"),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env={k: v for k, v in os.environ.items()},
    )
    assert proc.returncode == 0
    assert proc.stderr.strip() == "" and proc.stdout.strip() == "", proc.stderr
