"""The ``drake-flight`` command line: list, run with --set, the files it writes, errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from drake_flight.cli import main

REQUIRED_SIGNALS = {
    "position": 3,
    "quaternion": 4,
    "velocity": 3,
    "angular_velocity": 3,
    "reference_position": 3,
    "rotor_command": 6,
    "rotor_speed": 6,
    "f": 1,
    "desired_quaternion": 4,
}


def test_list_names_every_builtin_with_a_description(capsys):
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    names = {line.split()[0] for line in lines}
    assert {
        "hexarotor_three_phase",
        "hexarotor_three_phase_ideal",
        "hexarotor_attitude_grid",
    } <= names
    assert all(len(line.split()) > 3 for line in lines)


def test_run_with_overrides_writes_the_run_folder(tmp_path):
    out = tmp_path / "run"
    code = main(
        [
            "run",
            "hexarotor_three_phase",
            "--out",
            str(out),
            "--duration",
            "3",
            "--set",
            "multirotor.controller.gains.k_pp=10",
            "--set",
            "run.random_seed=7",
            "--quiet",
        ]
    )
    assert code == 0
    assert {"log.npz", "summary.json", "fig4.png", "replay.html"} <= {p.name for p in out.iterdir()}
    with np.load(out / "log.npz") as log:
        t = log["time"]
        assert t.ndim == 1 and t[-1] == pytest.approx(3.0, abs=0.011)
        for name, k in REQUIRED_SIGNALS.items():
            assert log[name].shape == (len(t), k), name
        assert np.allclose(np.linalg.norm(log["quaternion"], axis=1), 1.0)
        assert log["position"][-1, 2] > 0.5  # it took off
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok"
    assert summary["configuration"]["multirotor"]["controller"]["gains"]["k_pp"] == 10
    assert summary["configuration"]["run"]["random_seed"] == 7
    assert summary["configuration"]["run"]["duration_s"] == 3
    assert "take_off_time_s" in summary["results"]
    html = (out / "replay.html").read_text()
    assert "meshcat" in html.lower() and len(html) > 10_000
    png = (out / "fig4.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "yaml_text,message",
    [
        ("multirotor:\n  controler: {}\n", "multirotor.controler"),
        ("multirotor:\n  controller: {gains: {k_pp: -2}}\n", "multirotor.controller.gains.k_pp"),
        (
            "multirotor:\n  phases: [{zero_moment_direction: [0, 1]}]\n",
            "multirotor.phases[0].zero_moment_direction",
        ),
        ("multirotor: [\n", "bad.yaml:2:1: expected valid YAML"),
    ],
)
def test_bad_yaml_exits_2_with_the_field(tmp_path, yaml_text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml_text)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "drake_flight.cli",
            "run",
            str(path),
            "--out",
            str(tmp_path / "out"),
            "--quiet",
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert message in proc.stderr
    assert not (tmp_path / "out").exists()  # rejected before simulating


def test_help_lists_the_options():
    proc = subprocess.run(
        [sys.executable, "-m", "drake_flight.cli", "run", "--help"], capture_output=True, text=True
    )
    assert proc.returncode == 0
    for option in ["--out", "--duration", "--set", "--meshcat", "--quiet"]:
        assert option in proc.stdout


@pytest.mark.parametrize(
    "scenario,files,keys",
    [
        (
            "flying_humanoid_sim1",
            {"fig2.png", "fig3.png", "fig4.png"},
            {
                "com_position",
                "com_reference",
                "momentum",
                "momentum_reference",
                "thrust",
                "thrust_rate",
                "joint_velocity",
                "joint_velocity_reference",
                "joint_torque",
                "base_quaternion",
                "qp_iterations",
                "qp_status",
            },
        ),
        (
            "balancing_two_feet_stable",
            {"balancing.png", "stability.png"},
            {
                "com_position",
                "com_reference",
                "momentum_error",
                "joint_position",
                "joint_position_reference",
                "joint_error_norm",
                "joint_torque",
                "contact_wrench",
                "qp_status",
            },
        ),
    ],
)
def test_humanoid_runs_write_their_folders(tmp_path, scenario, files, keys):
    out = tmp_path / "run"
    assert main(["run", scenario, "--out", str(out), "--duration", "0.3", "--quiet"]) == 0
    assert files | {"log.npz", "summary.json", "replay.html"} <= {p.name for p in out.iterdir()}
    with np.load(out / "log.npz") as log:
        assert keys <= set(log.files)
        n = len(log["time"])
        assert all(log[k].shape[0] == n for k in keys)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["results"]
    if scenario.startswith("balancing"):
        assert summary["results"]["stability"]["stable"]["max_real_part"] < 0
        assert summary["results"]["stability"]["classical"]["zero_eigenvalues"] == 3


@pytest.mark.parametrize(
    "scenario",
    ["hexarotor_three_phase", "balancing_one_foot_stable", "flying_humanoid_sim1"],
)
def test_a_lean_run_then_report_gives_the_full_runs_files(tmp_path, scenario):
    """``--outputs log`` writes the log and summary only; ``drake-flight report`` then
    writes the same figures, byte for byte, and a replay of the same frames (Drake's
    contact-force arrows, drawn from a simulation step's results, can differ: within
    5 % in size)."""
    lean, full = tmp_path / "lean", tmp_path / "full"
    common = [scenario, "--duration", "1", "--quiet"]
    assert main(["run", *common, "--outputs", "log", "--out", str(lean)]) == 0
    assert {p.name for p in lean.iterdir() if not p.name.startswith(".")} == {
        "log.npz",
        "summary.json",
        "scenario.yaml",
    }
    assert main(["report", str(lean), "--quiet"]) == 0
    assert main(["run", *common, "--out", str(full)]) == 0
    written = {p.name for p in full.iterdir() if not p.name.startswith(".")}
    assert {p.name for p in lean.iterdir() if not p.name.startswith(".")} == written
    for name in written - {"log.npz", "summary.json", "scenario.yaml", "replay.html"}:
        assert (lean / name).read_bytes() == (full / name).read_bytes(), name
    sizes = [(folder / "replay.html").stat().st_size for folder in (lean, full)]
    assert abs(sizes[0] - sizes[1]) < 0.05 * sizes[1]
    assert set(json.loads((lean / "summary.json").read_text())["files"]) == written


def test_report_refuses_a_folder_without_a_log(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "RUN_DIR" in capsys.readouterr().err
