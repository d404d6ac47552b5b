"""``drake-flight``: list and run the papers' scenarios.

    drake-flight list
    drake-flight run SCENARIO [--out DIR] [--duration S] [--set KEY=VALUE ...]
                     [--meshcat] [--quiet]

SCENARIO is a built-in name (see ``list``) or a path to a YAML file. Bad input exits
with status 2 and a message naming the field; a run that fails exits with status 1
after writing what it logged.
"""

import argparse
import sys
from pathlib import Path

from drake_flight.errors import ConfigError


def _parser():
    p = argparse.ArgumentParser(prog="drake-flight", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the built-in scenarios")
    r = sub.add_parser("run", help="run a scenario and write its folder",
                       description="Run a scenario; writes log.npz, summary.json, figures "
                       "(PNG) and replay.html into --out.")
    r.add_argument("scenario", metavar="SCENARIO",
                   help="built-in scenario name or path to a scenario YAML file")
    r.add_argument("--out", type=Path, default=None,
                   help="output folder (default: runs/<scenario name>)")
    r.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated duration in seconds (default: the scenario's)")
    r.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="KEY=VALUE",
                   help="override a field, e.g. --set multirotor.controller.gains.k_pp=10 "
                   "(VALUE is YAML; repeatable)")
    r.add_argument("--meshcat", action="store_true",
                   help="also serve the run live in Meshcat (prints the URL; real time)")
    r.add_argument("--quiet", action="store_true", help="no progress bar or messages")
    return p


def main(argv=None):
    args = _parser().parse_args(argv)
    from drake_flight.scenarios.config import builtin_scenarios, load_scenario

    if args.command == "list":
        for name, path in builtin_scenarios().items():
            try:
                description = load_scenario(path).description
            except ConfigError as e:
                description = f"(invalid: {e})"
            print(f"{name:32s} {description}")
        return 0
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr))
    try:
        scenario = load_scenario(args.scenario, args.overrides)
        if args.duration is not None and not args.duration > 0:
            raise ConfigError("--duration", "a positive number of seconds", args.duration)
    except ConfigError as e:
        print(f"drake-flight: invalid scenario: {e}", file=sys.stderr)
        return 2
    from drake_flight.scenarios.run import run

    out = args.out or Path("runs") / scenario.name
    meshcat = None
    if args.meshcat:
        from pydrake.geometry import Meshcat

        meshcat = Meshcat()
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    say(f"running {scenario.name} -> {out}")
    summary = run(scenario=scenario, out_dir=out, duration_s=args.duration, meshcat=meshcat,
                  progress=not args.quiet, log=say)
    if summary.get("status") != "ok":
        failure = summary.get("failure") or {}
        print(f"drake-flight: run failed at t = {failure.get('time_s', float('nan')):.3f} s: "
              f"{failure.get('cause', 'see summary.json')}; logs kept in {out}",
              file=sys.stderr)
        return 1
    say(f"wrote {', '.join(sorted(p.name for p in Path(out).iterdir()))} in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
