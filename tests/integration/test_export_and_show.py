"""``drake-flight export RUN_DIR --csv`` (the log as CSV, units in the headers) and
``drake-flight show RUN_DIR`` (the replay and figures, opened or listed)."""

import csv
import re

import numpy as np
import pytest

from drake_flight.cli import main
from drake_flight.core.logs import load_log

PUSH = "{time_s: 0.01, kind: push, value: [0, 5, 0], duration_s: 0.01}"
DROPOUT = "{time_s: 0.01, kind: sensor_dropout, duration_s: 0.01}"
#: Scenarios and faults that make every paper log each of its optional signals.
RUNS = {
    "hexarotor_three_phase": [
        "faults=[{time_s: 0.01, kind: rotor_efficiency, target: 2, value: [0.8], "
        f"controller_knows: true}}, {DROPOUT}]"
    ],
    "flying_humanoid_sim1": [
        f"faults=[{{time_s: 0.01, kind: jet_cap, target: 1, value: [50], controller_knows: true}}, "
        f"{PUSH}]"
    ],
    "balancing_one_foot_stable": [f"faults=[{PUSH}]"],  # the stance sole welded in the tree
    "balancing_two_feet_contact_stable": [],
}
#: The unit Drake's coordinate suffixes imply (the plant's own naming, independent of the
#: joint-type table the export uses): free-body quaternion, translation, angular and
#: translational velocity; a revolute joint's angle and rate.
SUFFIX_UNITS = {
    r"_q[wxyz]$": "1",
    r"_[xyz]$": "m",
    r"_w[xyz]$": "rad/s",
    r"_v[xyz]$": "m/s",
    r"_q$": "rad",
    r"_w$": "rad/s",
}
HEADER = re.compile(r"^(?P<signal>\w+)\.(?P<component>.+) \[(?P<unit>[^\]]+)\]$")


#: Interactive runs (the operator's controls and the signals derived from them logged).
INTERACTIVE = ("hexarotor_three_phase_ideal", "flying_humanoid_sim1", "balancing_one_foot_stable")


@pytest.fixture(scope="module")
def meshcat():
    from drake_flight.core.run import new_meshcat

    return new_meshcat()


@pytest.fixture(scope="module", params=[*sorted(RUNS), *(f"interactive {s}" for s in INTERACTIVE)])
def lean_run(request, tmp_path_factory, meshcat):
    name = request.param.removeprefix("interactive ")
    out = tmp_path_factory.mktemp("export") / name
    if name != request.param:
        from drake_flight.core.config import load_scenario
        from drake_flight.core.run import run

        meshcat.DeleteAddedControls()
        scenario = load_scenario(name, ["run.duration_s=0.05"])
        summary = run(
            scenario=scenario,
            out_dir=out,
            meshcat=meshcat,
            progress=False,
            interactive=True,
            realtime_rate=1e3,
            outputs=("log",),
        )
        assert summary["status"] == "ok" and "operator_controls" in load_log(out / "log.npz")
        return out
    sets = [a for s in RUNS[name] for a in ("--set", s)]
    args = ["run", name, *sets, "--duration", "0.05", "--outputs", "log"]
    assert main([*args, "--out", str(out), "--quiet"]) == 0
    return out


def read_csv(path):
    with path.open() as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], float)


def test_export_writes_every_signal_with_units_and_the_logged_values(lean_run):
    assert main(["export", str(lean_run), "--csv", "--quiet"]) == 0
    logs = load_log(lean_run / "log.npz")
    folder = lean_run / "csv"
    assert {p.stem for p in folder.glob("*.csv")} == set(logs) - {"time"}
    for name, values in logs.items():
        if name == "time":
            continue
        header, table = read_csv(folder / f"{name}.csv")
        assert header[0] == "time [s]"
        values = values.reshape(len(logs["time"]), -1)
        assert len(header) == 1 + values.shape[1], name
        for column in header[1:]:
            match = HEADER.match(column)
            assert match and match["signal"] == name, column
            assert match["unit"] != "?", column
        np.testing.assert_array_equal(table[:, 0], logs["time"])  # repr round-trips
        np.testing.assert_array_equal(table[:, 1:], values, err_msg=name)


def test_plant_state_units_follow_drakes_coordinate_names(lean_run):
    main(["export", str(lean_run), "--csv", "--quiet"])
    header, _ = read_csv(lean_run / "csv" / "plant_state.csv")
    checked = 0
    for column in header[1:]:
        match = HEADER.match(column)
        component = match["component"]
        implied = [u for pattern, u in SUFFIX_UNITS.items() if re.search(pattern, component)]
        assert implied and match["unit"] == implied[0], column
        checked += 1
    assert checked == len(load_log(lean_run / "log.npz")["plant_state"][0])


def test_export_refuses_a_folder_without_a_log(tmp_path, capsys):
    assert main(["export", str(tmp_path), "--csv"]) == 2
    err = capsys.readouterr().err
    assert "RUN_DIR" in err and "log.npz" in err


def test_show_prints_the_replay_and_figures_without_a_display(tmp_path, monkeypatch, capsys):
    for name in ("replay.html", "fig4.png", "balancing.png"):
        (tmp_path / name).write_text("x")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    opened = []
    monkeypatch.setattr("webbrowser.open", opened.append)
    assert main(["show", str(tmp_path)]) == 0
    out = capsys.readouterr()
    assert out.out.split() == [
        str((tmp_path / n).resolve()) for n in ("replay.html", "balancing.png", "fig4.png")
    ]
    assert "no display" in out.err and opened == []


def test_show_opens_them_with_a_display(tmp_path, monkeypatch):
    for name in ("replay.html", "fig4.png"):
        (tmp_path / name).write_text("x")
    monkeypatch.setenv("DISPLAY", ":0")
    opened = []
    monkeypatch.setattr("webbrowser.open", opened.append)
    assert main(["show", str(tmp_path)]) == 0
    assert opened == [(tmp_path / n).resolve().as_uri() for n in ("replay.html", "fig4.png")]


def test_show_says_how_to_draw_a_lean_runs_figures(tmp_path, capsys):
    (tmp_path / "log.npz").write_text("x")
    assert main(["show", str(tmp_path)]) == 2
    assert "drake-flight report" in capsys.readouterr().err


def test_a_results_signals_carry_their_names_and_units(tmp_path):
    """Task 4 of a user, in Python: change two gains, run, read signals by name with their
    components and units (the same as the CSV export's headers), a 2-point sweep from the
    loaded Scenario in one process."""
    from drake_flight.core.config import load_scenario
    from drake_flight.core.export import run_signals
    from drake_flight.core.run import run
    from drake_flight.core.sweep import sweep
    from drake_flight.multirotor.diagram import simulate_multirotor

    scenario = load_scenario(
        "hexarotor_three_phase_ideal",
        ["multirotor.controller.gains.k_pp=8", "multirotor.controller.gains.k_delta=2"],
    )
    scenario.run.duration_s = 0.3
    result = simulate_multirotor(scenario=scenario)
    position = result.signals["position"]
    assert position.columns == ["x", "y", "z"] and position.units == ["m", "m", "m"]
    assert position.values.shape == (len(position.time), 3)
    assert result.signals["rotor_command"].units == ["(rad/s)^2"] * 6
    run(scenario=scenario, out_dir=tmp_path / "run", progress=False, outputs=["log"])
    from_folder = run_signals(tmp_path / "run")
    np.testing.assert_array_equal(from_folder["position"].values, position.values)
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="drake_flight\\[pandas\\]"):
            position.to_dataframe()
    else:
        frame = position.to_dataframe()
        assert list(frame.columns) == ["x [m]", "y [m]", "z [m]"]
    rows = sweep(
        scenario=scenario,
        grid={"multirotor.controller.gains.k_pp": [6, 12]},
        out_dir=tmp_path / "sweep",
        progress=False,
    )
    assert [r["multirotor.controller.gains.k_pp"] for r in rows] == [6, 12]
    assert all(r["status"] == "ok" for r in rows)
