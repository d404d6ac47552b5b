"""Parameter sweeps: the Cartesian product of a grid (x seeds), run in parallel with Dask.

Each run is identified by its parameters and a short hash of its resolved configuration
(``run_id``), loads the scenario itself from its path and overrides (plain, picklable
data), runs it with ``run`` into ``DIR/runs/<run_id>/`` and returns one row: its
parameters, seed, the scenario's scalar metrics, status (a run status of
``core.errors``, ``invalid``: rejected before simulating, with the ``field``, or
``error``: anything else) with its message, and wall time. A run whose ``row.json``
exists with the same configuration hash is complete and is not run again (re-running
the same command resumes a sweep; a changed ``--set`` or scenario runs anew).
Workers are processes (Drake Python systems are not thread-safe): a local cluster by
default, or an existing Dask scheduler; one local worker runs the points one after the
other in this process (no cluster to start).
"""

import csv
import hashlib
import html
import io
import itertools
import json
import logging
import re
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml

from drake_flight.core.config import load_scenario, read_yaml, scenario_tree
from drake_flight.core.errors import ConfigError, OutputError, interruption_from
from drake_flight.core.figures import readable, save_figure
from drake_flight.core.folders import OwnedFolder, owned_subfolder, write_file
from drake_flight.core.run import check_outputs, run
from drake_flight.core.scenario import Scenario
from drake_flight.core.simulation import stopping_on_signals

#: The override a sweep sets per seed.
SEED_KEY = "run.random_seed"


def parse_grid(texts: Sequence[str]) -> dict[str, list]:
    """['a.b=1,2,3', 'c=[[0,0],[1,1]]'] -> {'a.b': [1, 2, 3], 'c': [[0, 0], [1, 1]]}.

    VALUES is a YAML list, or comma-separated YAML scalars.
    """
    grid = {}
    for text in texts:
        if "=" not in text:
            raise ConfigError(
                "--grid", "KEY=V1,V2,... (e.g. multirotor.controller.gains.k_delta=0.5,1.3,3)", text
            )
        key, values = text.split("=", 1)
        try:
            parsed = read_yaml(values, f"--grid {key}")
            if not isinstance(parsed, list):
                parsed = [read_yaml(v, f"--grid {key}") for v in values.split(",")]
        except yaml.YAMLError as e:
            raise ConfigError(f"--grid {key}", "YAML values", values) from e
        if not parsed:
            raise ConfigError(f"--grid {key}", "at least one value", values)
        if key.strip() in grid:
            raise ConfigError(
                f"--grid {key.strip()}", "each key once (give all its values in one --grid)", text
            )
        grid[key.strip()] = parsed
    return grid


def _slug(value):
    text = json.dumps(value, separators=(",", ":")) if not isinstance(value, str) else value
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", text).strip("_")[:40]


def point_overrides(overrides: Sequence[str], point: dict) -> list[str]:
    """The ``--set`` list of one sweep point: the sweep's overrides, its grid values and
    (unless the grid sweeps it) its seed."""
    sets = list(overrides) + [f"{k}={json.dumps(v)}" for k, v in point["params"].items()]
    if SEED_KEY not in point["params"]:
        sets.append(f"{SEED_KEY}={point['seed']}")
    return sets


def sweep_points(
    grid: dict[str, list],
    seeds: int = 1,
    scenario: str | Path | None = None,
    overrides: Sequence[str] = (),
    progress: bool = False,
) -> list[dict]:
    """One dict per run: ``run_id`` (the readable grid values and seed, and a short hash
    of the resolved configuration), ``params`` {key: value}, ``seed``, ``key`` (that
    hash: a completed run is reused only if its key matches) and, for a point the
    scenario rejects, ``invalid`` (the ``ConfigError``'s message) and ``field``.

    A swept ``run.random_seed`` is the point's seed (``seeds`` must then be 1)."""
    if SEED_KEY in grid and seeds != 1:
        raise ConfigError("--seeds", f"1 when the grid sweeps {SEED_KEY} itself", seeds)
    keys = list(grid)
    points = []
    combos = itertools.product(*(grid[k] for k in keys))
    count = int(np.prod([len(grid[k]) for k in keys]))
    if progress and scenario is not None and count * seeds > 50:  # ~10 ms a point
        from tqdm import tqdm

        combos = tqdm(combos, total=count, unit="point", desc="checking the grid")
    for values in combos:
        for seed in range(seeds):
            params = dict(zip(keys, values))
            if SEED_KEY in params:
                seed = params[SEED_KEY]
            point = {"params": params, "seed": seed}
            resolved = {"scenario": str(scenario), "overrides": point_overrides(overrides, point)}
            if scenario is not None:
                try:
                    resolved = scenario_tree(load_scenario(scenario, resolved["overrides"]))
                except ConfigError as e:
                    point.update(invalid=str(e), field=e.field)
            point["key"] = hashlib.sha1(
                json.dumps(resolved, sort_keys=True, default=str).encode()
            ).hexdigest()[:8]
            name = "__".join(
                f"{k.split('.')[-1]}={_slug(v)}" for k, v in params.items() if k != SEED_KEY
            )
            readable = f"{name}__seed={seed}" if name else f"seed={seed}"
            point["run_id"] = f"{readable}__{point['key']}"
            points.append(point)
    return points


def flatten_metrics(results: dict | None, prefix: str = "") -> dict:
    """Scalars of a summary's ``results`` as flat {name: value}; a list of dicts such as
    ``phases`` or ``segments`` becomes phase<i>_..., segment<i>_..."""
    flat = {}
    for key, value in (results or {}).items():
        name = f"{prefix}{key}"
        if isinstance(value, (int, float, bool)) or value is None:
            flat[name] = value
        elif isinstance(value, dict):
            flat.update(flatten_metrics(value, f"{name}_"))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            singular = key[:-1] if key.endswith("s") else key
            for i, item in enumerate(value):
                flat.update(flatten_metrics(item, f"{prefix}{singular}{i}_"))
    return flat


def run_point(
    scenario: str,
    overrides: Sequence[str],
    point: dict,
    out_dir: Path | str,
    outputs: Sequence[str] = ("log",),
) -> dict:
    """Run one sweep point in this process, writing ``outputs`` (``run``'s); returns its
    row (never raises)."""
    start = time.perf_counter()
    run_dir = Path(out_dir) / "runs" / point["run_id"]
    row = {"run_id": point["run_id"], **point["params"], "seed": point["seed"], "key": point["key"]}
    try:
        if "invalid" in point:  # rejected when the points were made (sweep_points)
            row.update(status="invalid", field=point["field"], message=point["invalid"])
        else:
            loaded = load_scenario(scenario, point_overrides(overrides, point))
            summary = run(
                scenario=loaded, out_dir=run_dir, progress=False, outputs=outputs, background=False
            )
            failure = summary.get("failure") or {}
            if summary["status"] == "interrupted":  # a signal: the sweep stops, no row
                raise interruption_from(failure.get("cause", ""))
            row.update(
                status=summary["status"],
                message="" if not failure else f"t = {failure['time_s']:.4f} s: {failure['cause']}",
            )
            row.update(flatten_metrics(summary.get("results")))
    except ConfigError as e:
        row.update(status="invalid", field=e.field, message=str(e))
    except Exception as e:  # noqa: BLE001 -- a sweep reports, it does not stop
        row.update(status="error", message=f"{type(e).__name__}: {e}")
    row["wall_time_s"] = time.perf_counter() - start
    try:  # run() made the folder; a point refused before it ran has none yet
        owned_subfolder(run_dir.parent, run_dir.name, "run")
        write_file(run_dir / "row.json", json.dumps(row, default=float, indent=1))
    except (ConfigError, OutputError) as e:
        row["message"] = f"{row.get('message', '')}; row.json not written: {e}".lstrip("; ")
    return row


def _completed(out_dir, point):
    """The row of a completed run of this very configuration (its hash is in the run
    id), or None: a point without a whole ``row.json`` (interrupted, killed, or one
    whose row is damaged) is run again."""
    path = Path(out_dir) / "runs" / point["run_id"] / "row.json"
    try:
        row = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    ok = isinstance(row, dict) and row.get("run_id") == point["run_id"] and "status" in row
    return row if ok and row["status"] != "interrupted" else None


def sweep(
    *,
    scenario: str | Path | Scenario,
    grid: dict[str, list],
    out_dir: Path | str,
    seeds: int = 1,
    workers: int = 1,
    scheduler: str | None = None,
    overrides: Sequence[str] = (),
    progress: bool = True,
    outputs: Sequence[str] = ("log",),
) -> list[dict]:
    """Run the sweep; writes ``results.csv``, ``index.html`` and summary plots; returns
    the rows. ``scenario``: a built-in name, a YAML path, or a loaded ``Scenario`` (as
    changed in code). Every point is checked first: an invalid one raises
    ``ConfigError`` (its field, value and grid point) and nothing runs. Each point writes
    ``outputs`` beside its ``summary.json`` (default: its log only; ``drake-flight
    report`` draws a point's figures and replay later). ``workers``: 1 (the default from
    Python) runs the points one after the other in this process; more start a local
    Dask cluster of processes (a script then needs the ``if __name__ == "__main__":``
    guard, as any multiprocessing code)."""
    if isinstance(scenario, Scenario):
        import tempfile

        from drake_flight.core.run import save_scenario

        scenario.resolve()  # checked as it is now
        with tempfile.TemporaryDirectory(prefix="drake_flight_sweep_") as folder:
            path = Path(folder) / f"{scenario.name}.yaml"
            save_scenario(path, scenario_tree(scenario))
            return sweep(
                scenario=path,
                grid=grid,
                out_dir=out_dir,
                seeds=seeds,
                workers=workers,
                scheduler=scheduler,
                overrides=overrides,
                progress=progress,
                outputs=outputs,
            )
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise ConfigError("workers", "a positive integer", workers)
    out = Path(out_dir)
    outputs = check_outputs(outputs, "--outputs")
    load_scenario(scenario, list(overrides))  # validate the base first
    points = sweep_points(grid, seeds, scenario, overrides, progress)
    invalid = [p for p in points if "invalid" in p]
    if invalid:
        first = invalid[0]
        raise ConfigError(
            first["field"],
            f"valid values for every grid point ({len(invalid)} of {len(points)} invalid; "
            f"the first, {first['params']}: {first['invalid']})",
        )
    with OwnedFolder(out, "sweep"), stopping_on_signals():
        owned_subfolder(out, "runs", "runs")
        rows = {p["run_id"]: r for p in points if (r := _completed(out, p)) is not None}
        todo = [p for p in points if p["run_id"] not in rows]
        try:
            if todo and workers == 1 and not scheduler:
                _run_here(scenario, list(overrides), todo, out, progress, outputs, rows)
            elif todo:
                _run_parallel(
                    scenario,
                    list(overrides),
                    todo,
                    out,
                    workers,
                    scheduler,
                    progress,
                    outputs,
                    rows,
                )
        except KeyboardInterrupt:  # Ctrl-C, SIGTERM, SIGHUP: the rows so far are kept
            done = [rows[p["run_id"]] for p in points if p["run_id"] in rows]
            write_results(out / "results.csv", done)
            write_index(out, done, outputs)
            raise
        ordered = [rows[p["run_id"]] for p in points]
        write_results(out / "results.csv", ordered)
        plot_sweep(ordered, list(grid), out)
        write_index(out, ordered, outputs)
    return ordered


def _run_here(scenario, overrides, points, out, progress, outputs, rows):
    """The points one after the other in this process, each row put in ``rows`` (by
    run id) as it ends."""
    scenario = str(Path(scenario).resolve()) if Path(scenario).is_file() else str(scenario)
    if progress:
        from tqdm import tqdm

        points = tqdm(points, unit="run")
    for p in points:
        row = run_point(scenario, overrides, p, str(out.resolve()), tuple(outputs))
        rows[row["run_id"]] = row


def _connect(scheduler, workers, progress):
    """(client, cluster or None): a client of ``scheduler`` (``ConfigError`` naming
    ``--scheduler`` when it does not answer within 10 s), or of a local cluster whose
    worker processes ignore Ctrl-C (the sweep in the foreground stops them)."""
    import signal

    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError, ValueError, TypeError) as e:
            raise ConfigError(
                "--scheduler",
                "the address of a running Dask scheduler (tcp://HOST:PORT)",
                f"{scheduler}: {' '.join(str(e).split())[:80]}",
            ) from e
    # a process started with SIGINT ignored keeps ignoring it (Python installs no handler)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR if progress else logging.CRITICAL,
        )
    finally:
        signal.signal(signal.SIGINT, previous)
    return Client(cluster), cluster


def _run_parallel(scenario, overrides, points, out, workers, scheduler, progress, outputs, rows):
    """The points on Dask workers, each row put in ``rows`` (by run id) as it ends."""
    from dask.distributed import as_completed

    scenario = str(Path(scenario).resolve()) if Path(scenario).is_file() else str(scenario)
    client, cluster = _connect(scheduler, workers, progress)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(points), unit="run")
    try:
        futures = [
            client.submit(
                run_point,
                scenario,
                overrides,
                p,
                str(out.resolve()),
                tuple(outputs),
                key=f"drake_flight-{p['run_id']}-{time.time_ns()}",
                pure=False,
            )
            for p in points
        ]
        for future in as_completed(futures):
            row = future.result()
            rows[row["run_id"]] = row
            if bar is not None:
                bar.update(1)
    except BaseException:  # stopped: the cluster is closed without its noise
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        raise
    finally:
        if bar is not None:
            bar.close()
        client.close()
        if cluster is not None:
            cluster.close()


def write_results(path: Path | str, rows: list[dict]) -> None:
    """``results.csv``: one row per run, every key any row has as a column."""
    columns = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=columns)
    writer.writeheader()
    for row in rows:
        writer.writerow(
            {k: json.dumps(v) if isinstance(v, (list, dict)) else v for k, v in row.items()}
        )
    write_file(path, text.getvalue())


def plot_sweep(
    rows: list[dict], keys: list[str], out: Path, metrics: list[str] | None = None
) -> None:
    """One PNG per swept key: each numeric metric against it (ok runs, mean over seeds)."""
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("status") == "ok"]
    if not ok:
        return
    if metrics is None:  # numeric metrics, those that vary across the runs first; six

        def numeric(k):
            return [
                r.get(k)
                for r in ok
                if isinstance(r.get(k), (int, float))
                and not isinstance(r.get(k), bool)
                and np.isfinite(r.get(k))
            ]

        candidates = [
            k
            for k in ok[0]
            if k not in set(keys) | {"seed", "wall_time_s"}
            and not k.endswith(("_start_s", "_end_s"))
            and numeric(k)
        ]
        varying = [k for k in candidates if len(set(numeric(k))) > 1]
        metrics = (varying or candidates)[:6]
    if not metrics:
        return
    for key in keys:
        labels = list(dict.fromkeys(json.dumps(r[key]) for r in ok))
        fig, axes = plt.subplots(
            len(metrics), 1, figsize=(7, 2.2 * len(metrics)), sharex=True, squeeze=False
        )
        for ax, metric in zip(axes[:, 0], metrics):
            for i, label in enumerate(labels):
                values = [
                    r[metric]
                    for r in ok
                    if json.dumps(r[key]) == label and r.get(metric) is not None
                ]
                ax.plot([i] * len(values), values, "o", color="tab:blue", alpha=0.4)
                if values:
                    ax.plot(i, np.mean(values), "s", color="k")
            ax.set_ylabel(readable(metric), fontsize=9)
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xticks(range(len(labels)), labels, rotation=30, fontsize=9)
        axes[-1, 0].set_xlabel(key)  # as the user wrote it in --grid
        save_figure(fig, out / f"sweep_{_slug(key)}.png", dpi=90, tight=True)


_SORT_SCRIPT = """
function sortBy(col) {
  const table = document.getElementById("runs"), body = table.tBodies[0];
  const rows = Array.from(body.rows), th = table.tHead.rows[0].cells[col];
  const dir = th.dataset.dir === "asc" ? -1 : 1;
  for (const cell of table.tHead.rows[0].cells) delete cell.dataset.dir;
  th.dataset.dir = dir === 1 ? "asc" : "desc";
  const key = r => r.cells[col].dataset.v ?? r.cells[col].textContent;
  rows.sort((a, b) => {
    const x = key(a), y = key(b), nx = parseFloat(x), ny = parseFloat(y);
    return dir * (isNaN(nx) || isNaN(ny) ? x.localeCompare(y) : nx - ny);
  });
  rows.forEach(r => body.appendChild(r));
}
window.addEventListener("load", () => {  // index.html#sort=N opens sorted by column N
  const m = location.hash.match(/sort=(\\d+)/);
  if (m) sortBy(parseInt(m[1]));
});
"""


def write_index(out: Path | str, rows: list[dict], outputs: Sequence[str] = ("log",)) -> None:
    """``index.html``: one row per run (parameters, status, metrics, wall time), sortable
    by clicking a column header, linking each run's ``replay.html`` and figures, and the
    sweep's summary plots; says what each point wrote (``outputs``); plain HTML and
    inline script, openable from disk offline."""
    out = Path(out)
    columns = []
    for row in rows:
        columns += [k for k in row if k not in columns and k != "run_id"]

    def cell(value):
        if isinstance(value, float):
            return f'<td data-v="{value!r}">{value:.4g}</td>'
        text = json.dumps(value) if isinstance(value, (list, dict)) else str(value)
        return f"<td>{html.escape(text)}</td>"

    lines = []
    for row in rows:
        folder = out / "runs" / row["run_id"]
        links = (
            [f'<a href="runs/{html.escape(row["run_id"])}/replay.html">replay</a>']
            if (folder / "replay.html").exists()
            else []
        )
        links += [
            f'<a href="runs/{html.escape(row["run_id"])}/{p.name}">{p.stem}</a>'
            for p in sorted(folder.glob("*.png"))
        ]
        lines.append(
            f"<tr><td>{html.escape(row['run_id'])}</td><td>{' '.join(links)}</td>"
            + "".join(cell(row.get(c, "")) for c in columns)
            + "</tr>"
        )
    header = "".join(
        f'<th onclick="sortBy({i + 2})">{html.escape(c)}</th>' for i, c in enumerate(columns)
    )
    ok = sum(r.get("status") == "ok" for r in rows)
    plots = (
        " ".join(
            f'<a href="{html.escape(p.name)}">{html.escape(p.stem)}</a>'
            for p in sorted(out.glob("*.png"))
        )
        or "none"
    )
    write_file(
        out / "index.html",
        f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>sweep: {len(rows)} runs</title>
<style>body{{font:13px sans-serif}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:2px 6px}} th{{cursor:pointer;background:#eee}}
th[data-dir=asc]::after{{content:" \\25B2"}} th[data-dir=desc]::after{{content:" \\25BC"}}
</style><script>{_SORT_SCRIPT}</script></head><body>
<h3>{len(rows)} runs, {ok} ok</h3>
<p>Each run wrote summary.json and {html.escape(", ".join(outputs) or "nothing else")}
(<code>drake-flight report runs/RUN</code> writes a run's figures and replay from its log).
Summary plots: {plots}. Click a column header to sort.</p>
<table id="runs"><thead><tr><th onclick="sortBy(0)">run</th><th>files</th>{header}</tr>
</thead><tbody>
{chr(10).join(lines)}
</tbody></table></body></html>
""",
    )
