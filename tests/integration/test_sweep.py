"""``drake-flight sweep``: grid x seeds on Dask, failures as rows, resumable, remote scheduler."""

import csv
import json
import socket
import subprocess
import sys
import time

import pytest

from drake_flight.cli import main
from drake_flight.core.sweep import flatten_metrics, parse_grid, sweep_points

BASE = ["--set", "run.duration_s=2.0"]


def read_rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_grid_parsing_and_points():
    grid = parse_grid(
        [
            "multirotor.controller.gains.k_delta=0.5,1.3",
            "multirotor.initial_rpy_rad=[[0, 0, 0], [0.5, 0, 0]]",
        ]
    )
    assert grid["multirotor.controller.gains.k_delta"] == [0.5, 1.3]
    assert grid["multirotor.initial_rpy_rad"] == [[0, 0, 0], [0.5, 0, 0]]
    points = sweep_points(grid, seeds=3)
    assert len(points) == 2 * 2 * 3
    assert len({p["run_id"] for p in points}) == len(points)
    assert flatten_metrics({"a": 1.0, "phases": [{"b": 2}], "c": {"d": 3}}) == {
        "a": 1.0,
        "phase0_b": 2,
        "c_d": 3,
    }


def test_a_sweep_with_an_invalid_point_runs_nothing(tmp_path, capsys):
    """Every point is checked before a cluster starts: one invalid value exits 2 naming
    the field and the point, and nothing is written."""
    out = tmp_path / "sweep"
    args = [
        "sweep",
        "hexarotor_three_phase",
        *BASE,
        "--grid",
        "multirotor.controller.gains.k_ad=2.5,-1",
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "multirotor.controller.gains.k_ad" in err and "-1" in err and "1 of 2" in err
    assert not out.exists()


def test_local_sweep_with_failures_and_resume(tmp_path, capsys):
    out = tmp_path / "sweep"
    args = [
        "sweep",
        "hexarotor_three_phase",
        *BASE,
        "--grid",
        "multirotor.controller.gains.k_ad=2.5,500",
        "--seeds",
        "2",
        "--workers",
        "2",
        "--outputs",
        "figures,replay,log",
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(args) == 1  # some rows did not end ok
    assert "2 of 4 sweep runs did not end ok" in capsys.readouterr().err
    rows = read_rows(out / "results.csv")
    assert len(rows) == 4 and len({r["run_id"] for r in rows}) == 4
    status = {(r["multirotor.controller.gains.k_ad"], r["seed"]): r["status"] for r in rows}
    assert status[("2.5", "0")] == status[("2.5", "1")] == "ok"
    assert status[("500", "0")] == "tracking_lost"  # k_ad = 500 N m s: it tumbles
    failed = next(r for r in rows if r["status"] == "tracking_lost")
    assert "run.limits" in failed["message"]
    assert failed["message"].startswith("t = ")
    ok = [r for r in rows if r["status"] == "ok"]
    assert ok[0]["final_position_error_m"] != ok[1]["final_position_error_m"]  # 2 seeds
    # 2 s into the take-off to 1 m: three quarters of the way (0.26 m left for both seeds)
    assert all(0.1 < float(r["final_position_error_m"]) < 0.4 for r in ok)
    assert float(ok[0]["wall_time_s"]) > 0
    run_dir = out / "runs" / ok[0]["run_id"]
    assert {"log.npz", "summary.json", "replay.html", "fig4.png", "row.json"} <= {
        p.name for p in run_dir.iterdir()
    }
    assert (out / "sweep_multirotor.controller.gains.k_ad.png").exists()
    index = (out / "index.html").read_text()
    assert "figures, replay, log" in index and "sweep_multirotor.controller.gains.k_ad" in index
    # Resume: the completed rows are reused, not recomputed.
    stamps = {
        r["run_id"]: (out / "runs" / r["run_id"] / "row.json").stat().st_mtime_ns for r in rows
    }
    assert main(args) == 1
    for run_id, stamp in stamps.items():
        assert (out / "runs" / run_id / "row.json").stat().st_mtime_ns == stamp
    assert read_rows(out / "results.csv") == rows
    # Another --set is another configuration: new runs, not the old rows.
    changed = args[:2] + ["--set", "run.duration_s=1.0"] + args[4:]
    main(changed)
    new_rows = read_rows(out / "results.csv")
    assert not {r["run_id"] for r in new_rows} & set(stamps)
    assert all(float(r["wall_time_s"]) > 0 for r in new_rows)


def test_swept_seed_is_honoured_and_seeds_need_a_random_source(tmp_path, capsys):
    out = tmp_path / "seeds"
    assert (
        main(
            [
                "sweep",
                "hexarotor_three_phase",
                *BASE,
                "--grid",
                "run.random_seed=5,9",
                "--workers",
                "1",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    rows = read_rows(out / "results.csv")
    assert [r["seed"] for r in rows] == ["5", "9"]
    for row in rows:
        summary = json.loads((out / "runs" / row["run_id"] / "summary.json").read_text())
        assert summary["configuration"]["run"]["random_seed"] == int(row["seed"])
    assert (
        main(
            [
                "sweep",
                "hexarotor_three_phase_ideal",
                *BASE,
                "--grid",
                "multirotor.controller.gains.k_pp=6,12",
                "--seeds",
                "3",
                "--out",
                str(tmp_path / "x"),
                "--quiet",
            ]
        )
        == 2
    )
    assert "draws no random numbers" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_long_values_give_distinct_run_ids():
    long = [0.12345678901234, 0.12345678901234]
    grid = {"multirotor.initial_rpy_rad": [long + [0.12345678901234], long + [0.12345678901235]]}
    points = sweep_points(grid, 1, "hexarotor_three_phase_ideal")
    assert points[0]["run_id"].split("__")[0] == points[1]["run_id"].split("__")[0]
    assert points[0]["run_id"] != points[1]["run_id"]  # the hash tells them apart


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_scheduler(tmp_path):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--dashboard-address",
                ":0",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    time.sleep(2.0)
    procs.append(
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_worker",
                address,
                "--nthreads",
                "1",
                "--nworkers",
                "2",
                "--dashboard-address",
                ":0",
                "--local-directory",
                str(tmp_path),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    )
    from dask.distributed import Client

    with Client(address, timeout=30) as client:
        client.wait_for_workers(2, timeout=60)
    yield address
    for p in reversed(procs):
        p.terminate()
        p.wait(timeout=30)


def test_sweep_on_an_existing_scheduler(tmp_path, dask_scheduler):
    out = tmp_path / "remote"
    assert (
        main(
            [
                "sweep",
                "hexarotor_three_phase_ideal",
                *BASE,
                "--grid",
                "multirotor.controller.gains.k_delta=1.0,2.0",
                "--scheduler",
                dask_scheduler,
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    rows = read_rows(out / "results.csv")
    assert [r["status"] for r in rows] == ["ok", "ok"]
    summary = json.loads((out / "runs" / rows[1]["run_id"] / "summary.json").read_text())
    assert summary["configuration"]["multirotor"]["controller"]["gains"]["k_delta"] == 2.0


def test_bad_grid_is_rejected(tmp_path, capsys):
    assert (
        main(
            [
                "sweep",
                "hexarotor_three_phase_ideal",
                "--grid",
                "no_equals",
                "--out",
                str(tmp_path / "x"),
            ]
        )
        == 2
    )
    assert "--grid" in capsys.readouterr().err


def test_one_worker_runs_the_points_here_with_the_rows_of_a_cluster(tmp_path, monkeypatch):
    """``--workers 1`` runs the points in this process (no Dask cluster is started) and
    writes the rows two cluster workers write, wall times aside."""
    import drake_flight.core.sweep as sweep_module

    rows = {}
    for workers in (2, 1):
        if workers == 1:  # a cluster started now would fail the test

            def no_cluster(*args, **kwargs):
                raise AssertionError("a cluster was started for one worker")

            monkeypatch.setattr(sweep_module, "_run_parallel", no_cluster)
        out = tmp_path / str(workers)
        args = ["sweep", "hexarotor_three_phase", *BASE, "--grid"]
        args += ["multirotor.controller.gains.k_ad=2.5,3.0", "--workers", str(workers)]
        assert main([*args, "--out", str(out), "--quiet"]) == 0
        rows[workers] = [
            {k: v for k, v in r.items() if k != "wall_time_s"}
            for r in read_rows(out / "results.csv")
        ]
    assert rows[1] == rows[2] and len(rows[1]) == 2
