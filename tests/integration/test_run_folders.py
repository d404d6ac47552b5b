"""The project's folders (``core.folders``): it touches only what it wrote, inside folders
it owns; one writer per folder; every way a run stops leaves a folder that says what it
holds; damaged or oversized inputs get one line and exit 2."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from cli_process import cli

from drake_flight.cli import main
from drake_flight.core.config import load_scenario
from drake_flight.core.errors import ConfigError
from drake_flight.core.folders import LOCK, MARKER, OwnedFolder
from drake_flight.core.run import report_run, run

QUICK = ["hexarotor_three_phase_ideal", "--duration", "0.5", "--quiet"]


def visible(folder):
    return {p.name for p in Path(folder).iterdir() if not p.name.startswith(".")}


def one_line_error(proc, *words):
    """The process said what is wrong in one line on stderr, naming ``words``."""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def lean_run(tmp_path_factory):
    """A finished lean run's folder (log and summary), copied by the tests that damage it."""
    out = tmp_path_factory.mktemp("lean") / "run"
    assert main(["run", *QUICK, "--outputs", "log", "--out", str(out)]) == 0
    return out


def copy_run(source, dest):
    dest.mkdir()
    for p in source.iterdir():
        (dest / p.name).write_bytes(p.read_bytes())
    return dest


# -- writes and deletes outside the folder ---------------------------------------------


def test_names_listed_in_a_run_folder_never_delete_outside_it(tmp_path, lean_run):
    out = copy_run(lean_run, tmp_path / "run")
    victim, folder = tmp_path / "victim.txt", tmp_path / "precious"
    victim.write_text("precious")
    folder.mkdir()
    (folder / "data.csv").write_text("1,2\n")
    names = ["../victim.txt", str(victim), "../precious", "precious", "/etc/hostname", "..", "."]
    summary = json.loads((out / "summary.json").read_text())
    summary["files"] += names
    (out / "summary.json").write_text(json.dumps(summary))
    with (out / MARKER).open("a") as marker:
        marker.write("\n".join(names) + "\n")
    assert main(["run", *QUICK, "--outputs", "log", "--out", str(out)]) == 0
    assert victim.read_text() == "precious" and (folder / "data.csv").read_text() == "1,2\n"
    assert visible(out) == {"log.npz", "summary.json", "scenario.yaml"}


def test_a_folder_the_project_did_not_write_is_refused_and_left_alone(tmp_path, capsys):
    other = tmp_path / "exp1"
    other.mkdir()
    (other / "my_plot.png").write_bytes(b"mine")
    (other / "summary.json").write_text("{}")  # another tool's summary
    assert main(["run", *QUICK, "--out", str(other)]) == 2
    assert "--out" in capsys.readouterr().err
    assert (other / "my_plot.png").read_bytes() == b"mine" and visible(other) == {
        "my_plot.png",
        "summary.json",
    }
    sweep_dir = tmp_path / "sweep"
    sweep_dir.mkdir()
    (sweep_dir / "results.csv").write_text("mine\n")
    (sweep_dir / "index.html").write_text("mine\n")
    code = main(
        ["sweep", "hexarotor_three_phase_ideal", "--grid", "run.random_seed=0", "--workers", "1"]
        + ["--duration", "0.2", "--out", str(sweep_dir), "--quiet"]
    )
    assert code == 2
    assert (sweep_dir / "results.csv").read_text() == "mine\n"
    assert (sweep_dir / "index.html").read_text() == "mine\n"


def test_a_users_file_in_a_run_folder_is_kept_and_not_listed(tmp_path):
    out = tmp_path / "run"
    assert main(["run", *QUICK, "--outputs", "log", "--out", str(out)]) == 0
    (out / "my_plot.png").write_bytes(b"mine")  # a figure name, but not the project's
    assert main(["run", *QUICK, "--out", str(out)]) == 0
    assert (out / "my_plot.png").read_bytes() == b"mine"
    assert "my_plot.png" not in json.loads((out / "summary.json").read_text())["files"]


def test_report_and_export_never_write_through_a_link(tmp_path, lean_run):
    out = copy_run(lean_run, tmp_path / "run")
    victim = tmp_path / "victim.html"
    victim.write_text("precious")
    (out / "replay.html").symlink_to(victim)
    assert main(["report", str(out), "--quiet"]) == 0
    assert victim.read_text() == "precious"
    assert not (out / "replay.html").is_symlink() and (out / "replay.html").stat().st_size > 1e4
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (out / "csv").symlink_to(elsewhere)
    proc = cli("export", str(out), "--csv")
    assert proc.returncode == 2
    one_line_error(proc, "symbolic link")
    assert list(elsewhere.iterdir()) == []


@pytest.mark.parametrize("name", ["../../x", "/tmp/x", ".hidden", "a/b", ""])
def test_a_scenario_name_cannot_place_the_output_outside_runs(tmp_path, name):
    path = tmp_path / "s.yaml"
    path.write_text(
        f"name: {json.dumps(name)}\nmultirotor: {{vehicle: tilted_hexarotor}}\n"
        if name
        else "multirotor: {vehicle: tilted_hexarotor}\n"
    )
    if not name:  # no name: the file's stem, which is plain
        assert load_scenario(path).name == "s"
        return
    with pytest.raises(ConfigError) as e:
        load_scenario(path)
    assert e.value.field == "name"


# -- one writer per folder ---------------------------------------------------------------


def test_a_second_writer_is_refused_and_a_stale_lock_is_taken_over(tmp_path, capsys):
    out = tmp_path / "run"
    with OwnedFolder(out, "run"):  # another writer holds it (its own open file)
        assert main(["run", *QUICK, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert LOCK in err and str(os.getpid()) in err
        with pytest.raises(ConfigError, match="holds its lock"):
            report_run(out)
    (out / LOCK).write_text("999999")  # left by a process that died: no flock held
    assert main(["run", *QUICK, "--outputs", "log", "--out", str(out)]) == 0


# -- every way a run stops keeps what it has ------------------------------------------


@pytest.mark.parametrize("signum,code", [(signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_sigterm_and_sighup_end_a_run_as_ctrl_c_does(tmp_path, signum, code):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "drake_flight.cli", "run", "hexarotor_three_phase"]
        + ["--duration", "300", "--out", str(out), "--quiet"],
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not (out / "scenario.yaml").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(3.0)  # well into the simulation
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    name = signal.Signals(signum).name
    assert summary["status"] == "interrupted" and name in summary["failure"]["cause"]
    with np.load(out / "log.npz") as log:
        assert 0.5 < log["time"][-1] < 300
    assert set(summary["files"]) == visible(out)


def test_a_stop_while_the_files_are_written_leaves_a_summary_and_a_reusable_folder(
    tmp_path, monkeypatch
):
    import drake_flight.core.run as core_run

    def stopped(*args):
        raise KeyboardInterrupt

    out = tmp_path / "run"
    scenario = load_scenario("hexarotor_three_phase_ideal", ["run.duration_s=0.5"])
    monkeypatch.setattr(core_run, "save_replay", stopped)
    summary = run(scenario=scenario, out_dir=out, progress=False, background=False)
    assert summary["status"] == "interrupted" and "before its files" in summary["failure"]["cause"]
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["files"] == summary["files"] and "replay.html" not in on_disk["files"]
    assert "log.npz" in on_disk["files"] and set(on_disk["files"]) == visible(out)
    monkeypatch.undo()
    assert report_run(out, ["replay"]) == ["replay.html"]
    assert run(scenario=scenario, out_dir=out, progress=False)["status"] == "ok"


def test_a_run_killed_before_its_summary_leaves_a_folder_that_reruns(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "drake_flight.cli", "run", "hexarotor_three_phase"]
        + ["--duration", "300", "--out", str(out), "--quiet"],
    )
    deadline = time.monotonic() + 120
    while not (out / "scenario.yaml").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    proc.kill()
    proc.wait(timeout=60)
    assert not (out / "summary.json").exists()  # no summary that lies
    proc = cli("report", str(out))
    assert proc.returncode == 2
    one_line_error(proc, "log.npz")
    assert main(["run", *QUICK, "--outputs", "log", "--out", str(out)]) == 0


@pytest.fixture
def tiny_disk(tmp_path):
    """A 1 MB tmpfs (as root; skipped elsewhere): a full disk for the run to meet."""
    mount = tmp_path / "disk"
    mount.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs for the full-disk case needs root")
    made = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mount)], capture_output=True
    )
    if made.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {made.stderr.decode().strip()}")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=False)


def test_a_full_disk_ends_in_one_line_and_no_half_written_file(tiny_disk):
    out = tiny_disk / "run"
    proc = cli("run", *QUICK, "--out", str(out))  # the replay (2.4 MB) cannot fit
    assert proc.returncode == 1
    one_line_error(proc, str(out), "No space left")
    names = {p.name for p in out.iterdir()}
    assert not [n for n in names if n.endswith(".tmp")], names
    if "log.npz" in names:
        with np.load(out / "log.npz") as log:
            assert log["time"][-1] > 0.4
    assert "replay.html" not in names
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 1000


def test_an_export_into_a_read_only_folder_is_one_line(tmp_path, lean_run):
    read_only = tmp_path / "ro"
    read_only.mkdir()
    if os.geteuid() == 0:
        made = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(read_only)],
            capture_output=True,
        )
        if made.returncode != 0:
            pytest.skip("cannot mount a read-only tmpfs here")
    else:
        read_only.chmod(0o555)
    try:
        proc = cli("export", str(lean_run), "--csv", "--out", str(read_only / "csv"))
        assert proc.returncode == 2
        one_line_error(proc, "--out")
    finally:
        if os.geteuid() == 0:
            subprocess.run(["umount", "-l", str(read_only)], check=False)


def _sweep_argv(out, *extra):
    """Two hexarotor points of 180 s each (4-7 s of wall time apiece: the Ctrl-C tests
    interrupt the first 2 s after it starts; at 60 s, a fast machine had finished it)."""
    return [
        "sweep",
        "hexarotor_three_phase",
        "--grid",
        "multirotor.controller.gains.k_delta=1.0,1.3",
        "--duration",
        "180",
        "--workers",
        "1",
        "--outputs",
        "none",
        "--out",
        str(out),
        *extra,
    ]


def test_ctrl_c_stops_a_one_worker_sweep_and_the_interrupted_point_reruns(tmp_path):
    out = tmp_path / "sweep"
    proc = subprocess.Popen(
        [sys.executable, "-m", "drake_flight.cli", *_sweep_argv(out, "--quiet")],
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not list(out.glob("runs/*/scenario.yaml")) and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert not list(out.glob("runs/*/row.json"))  # the interrupted point has no row
    assert len(list(out.glob("runs/*/"))) == 1
    resumed = cli(*_sweep_argv(out, "--quiet"))  # the same command resumes it
    assert resumed.returncode == 0, resumed.stderr
    rows = sorted(out.glob("runs/*/row.json"))
    assert len(rows) == 2
    rows[0].write_text('{"run_id": ')  # a row cut short is run again, not a crash
    again = cli(*_sweep_argv(out, "--quiet"))
    assert again.returncode == 0, again.stderr
    assert json.loads(rows[0].read_text())["status"] == "ok"


# -- bounded inputs --------------------------------------------------------------------


def test_yaml_aliases_that_explode_are_refused_at_once(tmp_path):
    laughs = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, 9):
        laughs.append(f"a{i}: &a{i} [{','.join([f'*a{i - 1}'] * 9)}]")
    path = tmp_path / "laughs.yaml"
    path.write_text("\n".join(laughs) + "\nname: *a8\nmultirotor: {}\n")
    start = time.monotonic()
    proc = cli("run", str(path), "--quiet")
    assert time.monotonic() - start < 30
    assert proc.returncode == 2
    line = one_line_error(proc, "aliases")
    assert len(line) < 400
    nested, previous = ["&l0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"], "l0"
    for level in range(1, 6):
        nested.append(f"&l{level} [{', '.join([f'*{previous}'] * 10)}]")
        previous = f"l{level}"
    setting = cli("run", *QUICK, "--set", f"description=[{', '.join(nested)}]")
    assert setting.returncode == 2
    assert len(one_line_error(setting, "--set description", "aliases")) < 400


def test_a_key_written_twice_is_refused_naming_it_and_its_lines(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text("run:\n  duration_s: 0.5\n  duration_s: 3000\nmultirotor: {}\n")
    proc = cli("run", str(path), "--quiet")
    assert proc.returncode == 2
    one_line_error(proc, "duration_s", "line 3", "line 2")


@pytest.mark.parametrize(
    "argv,field",
    [
        (["--meshcat", "--meshcat-host", ""], "--meshcat-host"),
        (["--meshcat", "--meshcat-port", "70000"], "--meshcat-port"),
        (["--meshcat", "--meshcat-port", "80"], "--meshcat-port"),
        (["--set", "run.plant.penetration_allowance=-1"], "run.plant.penetration_allowance"),
        (["--set", "run.plant.contact_model=bogus"], "run.plant.contact_model"),
        (["--set", "run.plant.stiction_tolerance=.nan"], "run.plant.stiction_tolerance"),
        (["--set", "run.plant.sap_near_rigid_threshold=-1"], "run.plant.sap_near_rigid_threshold"),
        (
            ["--set", "run.plant.discrete_contact_approximation=x"],
            "run.plant.discrete_contact_approximation",
        ),
        (["--set", "run.log_period_s=1e-6", "--duration", "1"], "run.log_period_s"),
        (["--set", "run.visualization.publish_period=1e-5"], "run.visualization.publish_period"),
        (["--set", "run.max_log_mb=0"], "run.max_log_mb"),
    ],
)
def test_bounded_inputs_are_refused_before_the_run(tmp_path, argv, field):
    proc = cli("run", "hexarotor_three_phase_ideal", "--out", str(tmp_path / "r"), "--quiet", *argv)
    assert proc.returncode == 2, proc.stderr
    line = one_line_error(proc, field)
    if "period" in field:
        assert "MB" in line and "--force" in line  # the estimate, and the way past it


def test_a_meshcat_port_in_use_is_one_line(tmp_path):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        if port < 1024:
            pytest.skip("the free port found is below 1024")
        proc = cli("run", *QUICK, "--meshcat", "--meshcat-port", str(port), "--out", str(tmp_path))
    assert proc.returncode == 2
    one_line_error(proc, "--meshcat-port")


def test_a_scheduler_that_does_not_answer_is_one_line(tmp_path):
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]  # closed once the block ends
    start = time.monotonic()
    proc = cli(
        "sweep",
        "hexarotor_three_phase_ideal",
        "--grid",
        "run.random_seed=0,1",
        "--scheduler",
        f"tcp://127.0.0.1:{port}",
        "--duration",
        "0.2",
        "--out",
        str(tmp_path / "s"),
    )
    assert proc.returncode == 2 and time.monotonic() - start < 60
    one_line_error(proc, "--scheduler")


def test_a_grid_key_given_twice_is_refused(tmp_path):
    code = main(
        ["sweep", "hexarotor_three_phase_ideal", "--grid", "run.random_seed=0", "--grid"]
        + ["run.random_seed=1", "--out", str(tmp_path / "s"), "--quiet"]
    )
    assert code == 2


# -- locked joints keep their drives ------------------------------------------------------


def test_locked_joints_leave_the_kept_joints_drives_as_they_were():
    import xml.etree.ElementTree as ET

    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import JointActuatorIndex

    from drake_flight.core.model_files import add_model_file
    from drake_flight.core.resources import MODELS_DIR

    model = MODELS_DIR / "icub_balancer.sdf"
    joints = [j.get("name") for j in ET.parse(model).getroot().iter("joint")]
    joints = [j for j in joints if j]

    def drives(keep):
        plant = MultibodyPlant(0.001)
        add_model_file(plant, model, keep)
        plant.Finalize()
        found = {}
        for i in range(plant.num_actuators()):
            actuator = plant.get_joint_actuator(JointActuatorIndex(i))
            found[actuator.joint().name()] = (
                actuator.default_rotor_inertia() * actuator.default_gear_ratio() ** 2,
                actuator.default_gear_ratio(),
                actuator.joint().default_damping(),
            )
        return found

    every, kept = drives(joints), drives(joints[: len(joints) // 2])
    assert 0 < len(kept) < len(every)
    for name, drive in kept.items():
        assert drive == every[name], name
        assert drive[0] > 0 and drive[1] > 1  # the shipped model's drives are real ones


# -- the Python API as strict as the command line ---------------------------------------------


@pytest.mark.parametrize(
    "change,field",
    [
        ({"scenario": "hexarotor_three_phase_ideal"}, "scenario"),
        ({"outputs": "log"}, "outputs"),
        ({"outputs": ["logs"]}, "outputs"),
        ({"duration_s": -1}, "duration_s"),
        ({"duration_s": float("nan")}, "duration_s"),
        ({"out_dir": 3}, "out_dir"),
        ({"progress": "no"}, "progress"),
    ],
)
def test_run_refuses_wrong_arguments_naming_them(tmp_path, change, field):
    arguments = {
        "scenario": load_scenario("hexarotor_three_phase_ideal", ["run.duration_s=0.2"]),
        "out_dir": tmp_path / "run",
        **change,
    }
    with pytest.raises(ConfigError) as e:
        run(**arguments)
    assert e.value.field == field
    assert not (tmp_path / "run").exists()


def test_a_refused_run_touches_nothing(tmp_path, lean_run):
    out = copy_run(lean_run, tmp_path / "run")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    scenario = load_scenario("hexarotor_three_phase_ideal")
    scenario.section.controller.gains.k_pp = -1.0  # changed in code: checked again
    with pytest.raises(ConfigError, match="k_pp"):
        run(scenario=scenario, out_dir=out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_the_registry_loads_once_from_two_threads(tmp_path):
    script = textwrap.dedent(
        """
        import threading
        from drake_flight.core.config import load_scenario
        errors = []
        def load():
            try:
                load_scenario("hexarotor_three_phase_ideal")
            except Exception as e:
                errors.append(repr(e))
        threads = [threading.Thread(target=load) for _ in range(4)]
        [t.start() for t in threads]
        [t.join() for t in threads]
        print("errors", errors)
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0 and "errors []" in proc.stdout, proc.stdout + proc.stderr


# -- damaged inputs to report, show, export, --replay-controls ---------------------------------


def _damage(out, how):
    if how == "truncated log":
        data = (out / "log.npz").read_bytes()
        (out / "log.npz").write_bytes(data[: len(data) // 2])
    elif how == "log not npz":
        (out / "log.npz").write_text("not an archive")
    elif how == "log a single array":
        with (out / "log.npz").open("wb") as f:
            np.save(f, np.zeros(3))
    elif how == "short signals":
        with np.load(out / "log.npz") as log:
            logs = {k: log[k] for k in log.files}
        logs["position"] = logs["position"][:3]
        np.savez(out / "log.npz", **logs)
    elif how == "missing signal":
        with np.load(out / "log.npz") as log:
            logs = {k: log[k] for k in log.files if k != "rotor_speed"}
        np.savez(out / "log.npz", **logs)
    elif how == "truncated summary":
        (out / "summary.json").write_text('{"scenario": "hexa')
    elif how == "summary not an object":
        (out / "summary.json").write_text("[1, 2]")
    elif how == "another paper":
        summary = json.loads((out / "summary.json").read_text())
        summary["paper"] = "balancing"
        (out / "summary.json").write_text(json.dumps(summary))
    return {
        "truncated summary": "summary.json",
        "summary not an object": "summary.json",
        "another paper": "summary.json",
    }.get(how, "log.npz")


@pytest.mark.parametrize(
    "how",
    [
        "truncated log",
        "log not npz",
        "log a single array",
        "short signals",
        "missing signal",
        "truncated summary",
        "summary not an object",
        "another paper",
    ],
)
def test_damaged_run_folders_are_one_line_for_report_and_export(tmp_path, lean_run, how):
    out = copy_run(lean_run, tmp_path / "run")
    name = _damage(out, how)
    commands = [["report", str(out)], ["export", str(out), "--csv"]]
    if how == "missing signal":  # export writes the signals there are
        commands = commands[:1]
    for argv in commands:
        proc = cli(*argv)
        assert proc.returncode == 2, (argv, proc.stderr)
        one_line_error(proc, name)
    if name == "log.npz":
        proc = cli("run", *QUICK, "--replay-controls", str(out / "log.npz"))
        assert proc.returncode == 2
        one_line_error(proc, "--replay-controls")


def test_show_on_a_folder_that_is_not_a_run_is_one_line(tmp_path):
    proc = cli("show", str(tmp_path / "nowhere"), "--print")
    assert proc.returncode == 2
    one_line_error(proc, "RUN_DIR")


def test_ctrl_c_in_a_terminal_stops_a_two_worker_sweep_in_one_line(tmp_path):
    """Ctrl-C in a terminal reaches the whole process group (the sweep and its Dask
    workers): one line, exit 130, no worker left behind."""
    out = tmp_path / "sweep"
    argv = _sweep_argv(out, "--quiet")
    argv[argv.index("--workers") + 1] = "2"
    proc = subprocess.Popen(
        [sys.executable, "-m", "drake_flight.cli", *argv],
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.monotonic() + 180
    while not list(out.glob("runs/*/scenario.yaml")) and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(2.0)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    deadline = time.monotonic() + 15  # a worker's exit is reaped a moment later
    while time.monotonic() < deadline:
        left = subprocess.run(["pgrep", "-g", str(proc.pid), "-a"], capture_output=True, text=True)
        if not left.stdout.strip():
            break
        time.sleep(0.5)
    assert left.stdout.strip() == "", f"processes left in the group: {left.stdout}"


def test_a_large_grid_shows_its_progress_while_it_is_checked(tmp_path):
    values = ",".join(str(1.0 + 0.01 * i) for i in range(59)) + ",-1"  # the last is bad
    proc = cli(
        "sweep",
        "hexarotor_three_phase_ideal",
        "--grid",
        f"multirotor.controller.gains.k_delta={values}",
        "--out",
        str(tmp_path / "s"),
    )
    assert proc.returncode == 2
    assert "checking the grid" in proc.stderr and "60/60" in proc.stderr
    assert not (tmp_path / "s").exists()  # refused before anything is written


def test_a_value_that_turns_non_finite_in_the_loop_is_diverged(tmp_path):
    out = tmp_path / "run"
    argv = ["run", "hexarotor_three_phase_ideal", "--duration", "1", "--quiet"]
    argv += ["--set", "multirotor.controller.gains.k_pp=1e300", "--outputs", "log"]
    assert main([*argv, "--out", str(out)]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "diverged" and "non-finite" in summary["failure"]["cause"]


def test_a_grid_run_folder_reruns_and_keeps_a_users_file_in_a_point_folder(tmp_path):
    """The attitude grid writes a run folder per point under runs/ (each marked): a rerun
    clears them all but a point folder holding a file of the user's, which stays with
    that file (and the run's new files)."""
    out = tmp_path / "grid"
    argv = ["run", "hexarotor_attitude_grid", "--duration", "0.2", "--outputs", "log"]
    argv += ["--out", str(out), "--quiet"]
    assert main(argv) == 0
    points = sorted(p.name for p in (out / "runs").iterdir() if not p.name.startswith("."))
    assert len(points) == 9
    (out / "runs" / points[3] / "my_notes.txt").write_text("mine")
    (out / "runs" / points[5] / "log.npz").write_bytes(b"stale")  # replaced by the rerun
    assert main(argv) == 0
    assert (out / "runs" / points[3] / "my_notes.txt").read_text() == "mine"
    assert sorted(p.name for p in (out / "runs").iterdir() if not p.name.startswith(".")) == points
    with np.load(out / "runs" / points[5] / "log.npz") as log:
        assert log["time"][-1] == pytest.approx(0.2, abs=0.011)
