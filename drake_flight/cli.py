"""``drake-flight``: list and run the papers' scenarios.

    drake-flight list
    drake-flight run SCENARIO [--out DIR] [--duration S] [--set KEY=VALUE ...]
                     [--outputs figures,replay,log] [--meshcat [--interactive] [--rate R]]
                     [--replay-controls LOG] [--quiet]
    drake-flight report RUN_DIR [--outputs figures,replay]
    drake-flight compare RUN_DIR RUN_DIR ... --out DIR
    drake-flight sweep SCENARIO --grid KEY=V1,V2,... [--grid ...] [--seeds N]
                     [--duration S] [--outputs log] [--workers K] [--scheduler ADDRESS]
                     [--set KEY=VALUE ...] --out DIR

SCENARIO is a built-in name (see ``list``) or a path to a YAML file. Exit status: 0 ok,
1 the run failed (diverged, tracking_lost, qp_failed, failed; what it logged is kept) or
its folder could not be written (a full disk), 2 bad input (the message names the field),
130 / 143 / 129 interrupted by Ctrl-C / SIGTERM / SIGHUP (what was logged is kept).
"""

import argparse
import sys
from pathlib import Path

from drake_flight.core.errors import EXIT_CODES, ConfigError


def _parser():
    from drake_flight import __version__

    p = argparse.ArgumentParser(prog="drake-flight", description=__doc__.split("\n\n")[0])
    p.add_argument("--version", action="version", version=f"drake-flight {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the built-in scenarios")
    r = sub.add_parser(
        "run",
        help="run a scenario and write its folder",
        description="Run a scenario; writes log.npz, summary.json, figures "
        "(PNG) and replay.html into --out.",
        epilog="exit status: 0 ok, 1 the run failed (diverged, tracking_lost, "
        "qp_failed, failed; what it logged is kept) or its folder could not be written, "
        "2 bad input (the message names the field), 130 / 143 / 129 interrupted by "
        "Ctrl-C / SIGTERM / SIGHUP (what was logged is kept)",
    )
    r.add_argument(
        "scenario",
        metavar="SCENARIO",
        help="built-in scenario name or path to a scenario YAML file",
    )
    r.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default: runs/<scenario name>); a previous run "
        "there is replaced, a folder with other files refused",
    )
    r.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="simulated duration in seconds (default: the scenario's run.duration_s)",
    )
    r.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a field, e.g. --set multirotor.controller.gains.k_pp=10 "
        "or --set run.random_seed=3 (VALUE is YAML; repeatable)",
    )
    r.add_argument(
        "--meshcat",
        action="store_true",
        help="also serve the run live in Meshcat (prints the URL; real time)",
    )
    r.add_argument(
        "--meshcat-host",
        default="localhost",
        metavar="HOST",
        help="the interface Meshcat serves on (default localhost: this machine only; "
        "0.0.0.0 lets anyone on the network watch and, with --interactive, steer the run)",
    )
    r.add_argument(
        "--meshcat-port",
        type=int,
        default=None,
        metavar="PORT",
        help="Meshcat's port, 1024-65535 (default, or 0: the first free one from 7000)",
    )
    r.add_argument(
        "--interactive",
        action="store_true",
        help="with --meshcat: steer the run with Meshcat sliders and buttons "
        "(references, gains, failures, pushes; pause/resume, stop and save); "
        "live.png in --out is redrawn every second",
    )
    r.add_argument(
        "--rate",
        type=float,
        default=1.0,
        metavar="R",
        help="real-time rate of a --meshcat run (default 1.0)",
    )
    r.add_argument(
        "--replay-controls",
        type=Path,
        default=None,
        metavar="LOG",
        help="replay the operator controls recorded in an interactive run's "
        "log.npz (no browser needed)",
    )
    r.add_argument(
        "--outputs",
        default="figures,replay,log",
        metavar="LIST",
        help="what to write beside summary.json: a comma-separated subset of figures, "
        "replay, log (default all; 'drake-flight report' writes figures and replay later "
        "from the log)",
    )
    r.add_argument(
        "--force",
        action="store_true",
        help="run even when the log or replay would be larger than run.max_log_mb / "
        "run.max_replay_mb (the estimate is named when it is refused)",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar or messages")
    rp = run_dir_command(
        sub,
        "report",
        "write a finished run's figures and replay from its folder",
        "Write a finished run's figures and replay.html from the summary.json and "
        "log.npz in RUN_DIR (the same files the run writes).",
    )
    rp.add_argument(
        "--outputs",
        default="figures,replay",
        metavar="LIST",
        help="a comma-separated subset of figures, replay (default both)",
    )
    rp.add_argument("--quiet", action="store_true", help="no messages")
    sh = run_dir_command(
        sub,
        "show",
        "open a finished run's replay and figures (or print their paths)",
        "Open RUN_DIR's replay.html and figures in the web browser; without a display "
        "(e.g. over ssh), or with --print, print their paths.",
    )
    sh.add_argument("--print", dest="print_only", action="store_true", help="only print the paths")
    ex = run_dir_command(
        sub,
        "export",
        "write a finished run's log as CSV files with units in the headers",
        "Write RUN_DIR/log.npz as one CSV file per signal: a 'time [s]' column, then "
        "'signal.component [unit]' columns.",
    )
    ex.add_argument(
        "--csv", action="store_true", required=True, help="CSV files (the format exported)"
    )
    ex.add_argument(
        "--out", type=Path, default=None, metavar="DIR", help="output folder (default RUN_DIR/csv)"
    )
    ex.add_argument("--quiet", action="store_true", help="no messages")
    cp = sub.add_parser(
        "compare",
        help="compare finished runs of one paper (a table, overlay figures, an index)",
        description="Compare finished runs of one paper (e.g. your controller and the "
        "paper's on the same experiment): DIR/compare.md and compare.csv (each run's "
        "controller, status and key results), DIR/compare.png (the paper's main signals "
        "of every run on shared axes) and DIR/index.html (linking each run's figures "
        "and replay).",
    )
    cp.add_argument("run_dirs", metavar="RUN_DIR", type=Path, nargs="+", help="run folders")
    cp.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    cp.add_argument("--quiet", action="store_true", help="no messages")
    w = sub.add_parser(
        "sweep",
        help="run a grid of scenario variants in parallel (Dask)",
        description="Run the Cartesian product of --grid values (x --seeds) "
        "in parallel; writes DIR/results.csv, DIR/index.html, DIR/runs/<run>/ "
        "and summary plots. Re-running the same command skips completed runs.",
        epilog="exit status: 0 every run ok, 1 some runs failed or were "
        "invalid (counted on stderr), 2 bad input",
    )
    w.add_argument(
        "scenario",
        metavar="SCENARIO",
        help="built-in scenario name or path to a scenario YAML file",
    )
    w.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="a swept field and its values (comma-separated, or a YAML list); "
        "repeatable: the grid is their Cartesian product",
    )
    w.add_argument(
        "--seeds",
        type=int,
        default=1,
        metavar="N",
        help="random seeds 0..N-1 per grid point (default 1)",
    )
    w.add_argument(
        "--workers",
        type=int,
        default=2,
        metavar="K",
        help="local worker processes (default 2; 1: the points one after the other in "
        "this process; ignored with --scheduler)",
    )
    w.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="an existing Dask scheduler, e.g. tcp://127.0.0.1:8786",
    )
    w.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a field for every run",
    )
    w.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="simulated duration in seconds of every run (default: the scenario's)",
    )
    w.add_argument(
        "--outputs",
        default="log",
        metavar="LIST",
        help="what each run writes beside its summary.json: a comma-separated subset of "
        "figures, replay, log, or 'none' (default log: 'drake-flight report "
        "DIR/runs/RUN' draws a run's figures and replay later)",
    )
    w.add_argument("--out", type=Path, required=True, help="output folder")
    w.add_argument("--quiet", action="store_true", help="no progress bar or messages")
    return p


def run_dir_command(sub, name, help, description):
    """A subcommand on a finished run's folder (its RUN_DIR argument declared)."""
    parser = sub.add_parser(name, help=help, description=description)
    parser.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="a run's folder")
    return parser


def main(argv=None):
    args = _parser().parse_args(argv)
    from drake_flight.core.config import TOP_LEVEL_KEYS, builtin_scenarios, load_scenario

    if args.command == "list":
        import yaml

        try:
            scenarios = builtin_scenarios()
            width = max(map(len, scenarios), default=0)
            for name, path in scenarios.items():
                tree = yaml.safe_load(path.read_text()) or {}
                paper = next((k for k in tree if k not in TOP_LEVEL_KEYS), "")
                print(f"{name:{width}s} {paper:16s} {tree.get('description', '')}")
        except BrokenPipeError:  # e.g. piped into head
            sys.stderr.close()
        return 0
    if args.command == "show":
        return _show(args)
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr))
    if args.quiet:  # Drake's info lines (Meshcat's URL of a private recorder) and Dask's
        import logging

        logging.getLogger("drake").setLevel(logging.WARNING)
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        logging.getLogger("drake_flight").setLevel(logging.ERROR)  # the compile notice
    if args.command == "sweep":
        return _sweep(args, say)
    on_a_folder = {"report": _report, "export": _export, "compare": _compare}
    if args.command in on_a_folder:
        from drake_flight.core.errors import STOP_SIGNALS, interruption
        from drake_flight.core.simulation import stopping_on_signals

        try:
            with stopping_on_signals():
                return on_a_folder[args.command](args, say)
        except KeyboardInterrupt as e:  # what was written is whole (core.folders)
            print(f"drake-flight: {args.command} interrupted ({interruption(e)})", file=sys.stderr)
            return STOP_SIGNALS[interruption(e)]
    try:
        overrides = args.overrides + duration_override(args.duration)
        outputs = parse_outputs(args.outputs)
        scenario = load_scenario(args.scenario, overrides)
        if args.interactive and not args.meshcat:
            raise ConfigError(
                "--interactive",
                "--meshcat as well (the controls live in the Meshcat page)",
                "--interactive alone",
            )
        if not (0 < args.rate < float("inf")):
            raise ConfigError("--rate", "a positive, finite real-time rate", args.rate)
        check_meshcat_address(args.meshcat_host, args.meshcat_port)
        if args.force:
            scenario.run.max_log_mb = scenario.run.max_replay_mb = float("inf")
    except ConfigError as e:
        print(f"drake-flight: invalid scenario: {e}", file=sys.stderr)
        return 2
    from drake_flight.core.errors import OutputError, interrupted_exit_code
    from drake_flight.core.run import run

    out = args.out or Path("runs") / scenario.name
    meshcat = None
    if args.meshcat:
        from drake_flight.core.run import new_meshcat

        try:
            meshcat = new_meshcat(args.meshcat_host, args.meshcat_port or None)
        except ConfigError as e:
            print(f"drake-flight: invalid scenario: {e}", file=sys.stderr)
            return 2
        local = args.meshcat_host in LOCAL_HOSTS
        where = "this machine only" if local else "the network"
        print(f"Meshcat: {meshcat.web_url()} (served to {where})", flush=True)
    say(f"running {scenario.name} -> {out}")
    try:
        summary = run(
            scenario=scenario,
            out_dir=out,
            meshcat=meshcat,
            progress=not args.quiet,
            log=say,
            interactive=args.interactive,
            realtime_rate=args.rate,
            recorded_controls=args.replay_controls,
            outputs=outputs,
        )
    except ConfigError as e:  # found while building the diagram, before the simulation
        print(f"drake-flight: invalid scenario: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:  # before the folder was claimed
        from drake_flight.core.errors import STOP_SIGNALS, interruption

        print(f"drake-flight: interrupted ({interruption(e)})", file=sys.stderr)
        return STOP_SIGNALS[interruption(e)]
    except OutputError as e:  # a full disk: nothing half-written is left looking whole
        print(
            f"drake-flight: {e.strerror}; the run folder {out} keeps the files its "
            "summary.json (if written) lists",
            file=sys.stderr,
        )
        return 1
    status, failure = summary.get("status"), summary.get("failure") or {}
    if status == "interrupted":
        when = failure.get("time_s")
        say(
            f"{failure.get('cause')}"
            + (f" at t = {when:.2f} s" if when is not None else "")
            + f"; wrote {', '.join(summary['files'])} in {out}"
        )
        cause = failure.get("cause", "")
        code = 0 if "operator" in cause else interrupted_exit_code(cause)
    elif status != "ok":
        print(
            f"drake-flight: run {status} at t = {failure.get('time_s', float('nan')):.3f} "
            f"s: {failure.get('cause', 'see summary.json')}; logs kept in {out}",
            file=sys.stderr,
        )
        code = EXIT_CODES.get(status, 1)
    else:
        code = 0
    say(end_line(scenario, summary, out))
    if meshcat is not None and sys.stdin.isatty():
        keep_serving(meshcat)
    return code


#: Hosts that serve Meshcat to this machine only.
LOCAL_HOSTS = ("localhost", "127.0.0.1", "::1")


def check_meshcat_address(host, port):
    """``ConfigError`` for a Meshcat host that is empty (an unset variable would bind
    every interface) or a port outside 1024-65535 (0 or none: the first free one)."""
    if not isinstance(host, str) or not host.strip():
        raise ConfigError(
            "--meshcat-host",
            "a host name or address (localhost: this machine only; 0.0.0.0: the network)",
            host,
        )
    if port is not None and port != 0 and not 1024 <= port <= 65535:
        raise ConfigError("--meshcat-port", "a port in 1024-65535, or 0 (the first free one)", port)


def end_line(scenario, summary, out):
    """The line a run ends with: status, simulated time, the paper's key results and the
    run folder with its files."""
    from drake_flight.core.registry import get_paper

    results = summary.get("results") or {}
    keys = [k for k in get_paper(scenario.paper).key_results if isinstance(results.get(k), float)]
    shown = "".join(f"; {k} {results[k]:.4g}" for k in keys)
    return (
        f"{scenario.name}: {summary.get('status')} after {summary.get('simulated_s', 0):.2f} "
        f"simulated s{shown}; wrote {', '.join(summary.get('files', []))} in {out}"
    )


def keep_serving(meshcat):
    """Keep the finished run in Meshcat until Enter or Ctrl-C (a terminal only)."""
    print(
        f"The run stays at {meshcat.web_url()}: press Enter (or Ctrl-C) to quit.",
        file=sys.stderr,
        flush=True,
    )
    try:
        sys.stdin.readline()
    except KeyboardInterrupt:
        pass


def duration_override(duration_s):
    """The ``--set`` of a ``--duration`` (none without one); ``ConfigError`` if it is not a
    positive, finite number of seconds."""
    if duration_s is None:
        return []
    if not (0 < duration_s < float("inf")):
        raise ConfigError("--duration", "a positive, finite number of seconds", duration_s)
    return [f"run.duration_s={duration_s!r}"]


def parse_outputs(text):
    """``--outputs``' comma-separated list ('none': empty), checked."""
    from drake_flight.core.run import check_outputs

    names = [] if text.strip() == "none" else [t.strip() for t in text.split(",") if t.strip()]
    return check_outputs(names)


def _report(args, say):
    from drake_flight.core.errors import OutputError
    from drake_flight.core.run import report_run

    try:
        outputs = parse_outputs(args.outputs)
        written = report_run(args.run_dir, outputs)
    except ConfigError as e:
        print(f"drake-flight: invalid report: {e}", file=sys.stderr)
        return 2
    except OutputError as e:
        print(f"drake-flight: {e.strerror}", file=sys.stderr)
        return 1
    say(f"wrote {', '.join(written)} in {args.run_dir}")
    return 0


def has_display():
    """Whether a browser window can open here (macOS, Windows, or an X/Wayland display)."""
    import os

    return sys.platform in ("darwin", "win32") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )


def _show(args):
    from drake_flight.core.export import viewable_files

    try:
        files = viewable_files(args.run_dir)
    except ConfigError as e:
        print(f"drake-flight: invalid run folder: {e}", file=sys.stderr)
        return 2
    if args.print_only or not has_display():
        if not args.print_only:
            print("no display here: open these in a browser", file=sys.stderr)
        for path in files:
            print(path.resolve())
        return 0
    import webbrowser

    for path in files:
        print(f"opening {path}", file=sys.stderr)
        webbrowser.open(path.resolve().as_uri())
    return 0


def _export(args, say):
    from drake_flight.core.export import export_csv

    try:
        written = export_csv(args.run_dir, args.out)
    except ConfigError as e:
        print(f"drake-flight: invalid export: {e}", file=sys.stderr)
        return 2
    folder = written[0].parent if written else args.out
    say(f"wrote {len(written)} CSV files (one per signal, units in the headers) in {folder}")
    return 0


def _compare(args, say):
    from drake_flight.core.compare import compare_runs
    from drake_flight.core.errors import OutputError

    try:
        rows = compare_runs(args.run_dirs, args.out)
    except ConfigError as e:
        print(f"drake-flight: invalid comparison: {e}", file=sys.stderr)
        return 2
    except OutputError as e:
        print(f"drake-flight: {e.strerror}", file=sys.stderr)
        return 1
    for row in rows:
        say(f"{row['run']}: {row['controller']}, {row['status']}")
    say(f"wrote compare.md, compare.csv, compare.png and index.html in {args.out}")
    return 0


def _sweep(args, say):
    from drake_flight.core.sweep import parse_grid, sweep

    try:
        grid = parse_grid(args.grid)
        overrides = args.overrides + duration_override(args.duration)
        outputs = parse_outputs(args.outputs)
        if args.seeds < 1:
            raise ConfigError("--seeds", "a positive integer", args.seeds)
        if args.workers < 1:
            raise ConfigError("--workers", "a positive integer", args.workers)
        from drake_flight.core.config import load_scenario, resolve_scenario_path

        resolve_scenario_path(args.scenario)
        base = load_scenario(args.scenario, overrides)
        from drake_flight.core.registry import get_paper

        if args.seeds > 1 and not get_paper(base.paper).random_sources(base):
            raise ConfigError(
                "--seeds",
                "1: this scenario draws no random numbers (every "
                "seed would give the same run; switch a noise source on)",
                args.seeds,
            )
    except ConfigError as e:
        print(f"drake-flight: invalid sweep: {e}", file=sys.stderr)
        return 2
    try:
        rows = sweep(
            scenario=args.scenario,
            grid=grid,
            out_dir=args.out,
            seeds=args.seeds,
            workers=args.workers,
            scheduler=args.scheduler,
            overrides=overrides,
            progress=not args.quiet,
            outputs=outputs,
        )
    except ConfigError as e:
        print(f"drake-flight: invalid sweep: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        from drake_flight.core.errors import STOP_SIGNALS, interruption

        print(
            f"drake-flight: sweep interrupted ({interruption(e)}); the runs completed so far "
            f"are in {args.out / 'results.csv'} (the same command resumes it)",
            file=sys.stderr,
        )
        return STOP_SIGNALS[interruption(e)]
    except OSError as e:
        print(f"drake-flight: sweep stopped: {e.strerror or e}", file=sys.stderr)
        return 1
    counts = {}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    summary = (
        f"{len(rows)} runs: "
        + ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
        + f"; results in {args.out / 'results.csv'}, index {args.out / 'index.html'}"
    )
    bad = len(rows) - counts.get("ok", 0)
    if bad:
        print(
            f"drake-flight: {bad} of {len(rows)} sweep runs did not end ok ({summary})",
            file=sys.stderr,
        )
        return 1
    say(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
