"""Nava et al. 2016's figures, one configuration each, run and measured: the table of
the manual's balancing page (``docs/papers/balancing.md``) comes from here.

    python -m drake_flight.balancing.reproduction [--out runs/reproduction]
        [--models DIR] [--only fig3 ...] [--json FILE] [--page FILE]

Each ``Reproduction`` names the figure, the paper's setup and claim, the scenario with
its overrides (``{models}``: the folder of the iCub URDFs that are not shipped, e.g.
``iCubGazeboV2_5.urdf``), what each choice is and where it comes from, and how the claim
is judged on the measurements (``measure``). ``--json`` keeps the measurements (the
project's: ``docs/generated/balancing_reproduction.json``), ``--page`` rewrites the table
between a page's markers (``docs/papers/balancing.md``); a test re-runs the rows and
compares them with the file, and the page with the file.
"""

import argparse
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: Growth of the per-period peak of |q~| from the second period to the last that counts
#: as the zero dynamics growing (Figs. 2, 3), and the bound that counts as bounded (4, 5).
GROWING, BOUNDED = 1.10, 1.02


@dataclass(frozen=True)
class Reproduction:
    """One figure's configuration. ``claim``: "momentum converges", "grows" or
    "bounded" (judged by ``verdict``); ``configuration``: each choice with its source;
    ``needs``: a model file of ``{models}`` the row needs ("" for the shipped model)."""

    key: str
    figure: str
    paper_setup: str
    claim: str
    scenario: str
    overrides: tuple[str, ...]
    configuration: str
    needs: str = ""

    def command(self) -> str:
        """The command line, as the manual shows it: ``DIR`` for the models' folder, a
        posture in the iCub URDFs' signs by its name in this module."""
        shown = [POSTURE_NAMES.get(o, o).replace("{models}", "DIR") for o in self.overrides]
        sets = " ".join(f"--set {o!r}" if " " in o else f"--set {o}" for o in shown)
        return f"drake-flight run {self.scenario} {sets}".strip()


GAZEBO = (
    "balancing.robot=icub_gazebo_v2_5",
    "balancing.robot_model_file={models}/iCubGazeboV2_5.urdf",
)
#: The two-feet posture of the shipped scenarios in the iCub URDFs' signs.
ICUB_TWO_FEET_POSTURE = (
    "balancing.initial_joint_positions_rad={l_knee: -0.2, l_hip_pitch: 0.1, "
    "l_ankle_pitch: -0.1, r_knee: -0.2, r_hip_pitch: 0.1, r_ankle_pitch: -0.1, "
    "l_shoulder_roll: 0.3, r_shoulder_roll: 0.3, l_elbow: 0.5, r_elbow: 0.5}"
)
LINKS_ONLY_1MS = (
    "balancing.drive_inertia=none",
    "run.plant.time_step=0.001",
    "balancing.controller_period_s=0.001",
)

CONTINUOUS = "continuous time (radau3, 1e-6), sole welded"
OURS = "ours K_p = 10, K_i = 30 / 10, K_p^j = 10, K_d^j = 6.3 (K̄_p, K̄_d for Lemma 2)"
ROWS = (
    Reproduction(
        "fig1",
        "Fig. 1",
        "custom setup (ode15s), one foot, classical law (15)",
        "momentum converges",
        "balancing_one_foot_classical_continuous",
        (),
        f"shipped model, links' inertia only (no drives, as the URDF); {OURS}; "
        f"Moore-Penrose; {CONTINUOUS}",
    ),
    Reproduction(
        "fig2",
        "Fig. 2",
        "custom setup (ode15s), one foot, classical law (15)",
        "grows",
        "balancing_one_foot_classical_continuous",
        (),
        "as Fig. 1",
    ),
    Reproduction(
        "fig2_drives",
        "Fig. 2",
        "custom setup (ode15s), one foot, classical law (15)",
        "grows",
        "balancing_one_foot_classical_continuous",
        ("balancing.drive_inertia=both",),
        "as Fig. 1 with the drives' reflected inertia (configRobotSim.m) in robot and model",
    ),
    Reproduction(
        "fig4",
        "Fig. 4",
        "custom setup (ode15s), one foot, Lemma 2",
        "bounded",
        "balancing_one_foot_classical_continuous",
        ("balancing.variant=stable",),
        "as Fig. 1, Lemma 2",
    ),
    Reproduction(
        "fig4_drives",
        "Fig. 4",
        "custom setup (ode15s), one foot, Lemma 2",
        "bounded",
        "balancing_one_foot_classical_continuous",
        ("balancing.variant=stable", "balancing.drive_inertia=both"),
        "as Fig. 2's with the drives, Lemma 2",
    ),
    Reproduction(
        "fig3",
        "Fig. 3",
        "Gazebo, two feet, classical law (16)-(19)",
        "grows",
        "balancing_two_feet_contact_classical",
        (),
        f"shipped model with drives (both); {OURS}; Moore-Penrose; 5 ms; feet on the "
        "ground (hydroelastic)",
    ),
    Reproduction(
        "fig3_links",
        "Fig. 3",
        "Gazebo, two feet, classical law (16)-(19)",
        "grows",
        "balancing_two_feet_classical",
        (*LINKS_ONLY_1MS, "balancing.gains.posture_kd=[0.0]"),
        "shipped model, links' inertia only (Gazebo simulated the URDF), K_d^j = 0 "
        "(gains.m: dampings 0), K_p^j = 10; Moore-Penrose; 1 ms; soles welded",
    ),
    Reproduction(
        "fig3_gazebo",
        "Fig. 3",
        "Gazebo, two feet, classical law (16)-(19)",
        "grows",
        "balancing_two_feet_classical",
        (*GAZEBO, ICUB_TWO_FEET_POSTURE),
        f"iCubGazeboV2_5 (joint damping 1.0, raised link inertias, no drives); {OURS}; "
        "Moore-Penrose; 5 ms; soles welded",
        needs="iCubGazeboV2_5.urdf",
    ),
    Reproduction(
        "fig5",
        "Fig. 5",
        "Gazebo, two feet, Lemma 2",
        "bounded",
        "balancing_two_feet_contact_stable",
        (),
        "as Fig. 3's first row, Lemma 2",
    ),
    Reproduction(
        "fig5_links",
        "Fig. 5",
        "Gazebo, two feet, Lemma 2",
        "bounded",
        "balancing_two_feet_stable",
        LINKS_ONLY_1MS,
        "shipped model, links' inertia only; K̄_p = 10, K̄_d = 6.3 (Lemma 2 needs K̄_d "
        "> 0); Moore-Penrose; 1 ms; soles welded",
    ),
    Reproduction(
        "fig5_gazebo",
        "Fig. 5",
        "Gazebo, two feet, Lemma 2",
        "bounded",
        "balancing_two_feet_stable",
        (*GAZEBO, ICUB_TWO_FEET_POSTURE),
        "as Fig. 3's iCubGazeboV2_5 row, Lemma 2",
        needs="iCubGazeboV2_5.urdf",
    ),
    Reproduction(
        "fig6_7",
        "Figs. 6, 7",
        "the real iCub, two feet, Lemma 2 (1 kHz torque loop), joint and CoM errors",
        "bounded",
        "balancing_two_feet_contact_stable",
        (
            "balancing.robot=icub_genova04",
            "balancing.robot_model_file={models}/iCubGenova04.urdf",
            ICUB_TWO_FEET_POSTURE,
        ),
        f"iCubGenova04 (CAD inertias) with the iCub 2.5's drives; {OURS}; Moore-Penrose; "
        "5 ms; feet on the ground (a simulation, not the robot)",
        needs="iCubGenova04.urdf",
    ),
)


#: The authors' one-foot posture (initStateMachine.m, state 3) in the iCub URDFs' signs.
GAZEBO_ONE_FOOT_POSTURE = (
    "balancing.initial_joint_positions_rad={torso_pitch: 0.0864, torso_roll: 0.0258, "
    "torso_yaw: 0.0152, l_shoulder_pitch: 0.1253, l_shoulder_roll: 0.8135, "
    "l_shoulder_yaw: 0.3051, l_elbow: 0.7928, r_shoulder_pitch: 0.0563, "
    "r_shoulder_roll: 0.6789, r_shoulder_yaw: 0.334, r_elbow: 0.6214, l_hip_pitch: -0.0015, "
    "l_hip_roll: -0.1109, l_hip_yaw: -0.0001, l_knee: 0.0003, l_ankle_pitch: 0.016, "
    "l_ankle_roll: 0.163, r_hip_pitch: 0.0005, r_hip_roll: 0.0793, r_hip_yaw: -0.0014, "
    "r_knee: -0.0051, r_ankle_pitch: 0.0073, r_ankle_roll: -0.1151}"
)
#: How ``Reproduction.command`` shows the postures (the values are these constants).
POSTURE_NAMES = {
    ICUB_TWO_FEET_POSTURE: "balancing.initial_joint_positions_rad=ICUB_TWO_FEET_POSTURE",
    GAZEBO_ONE_FOOT_POSTURE: "balancing.initial_joint_positions_rad=GAZEBO_ONE_FOOT_POSTURE",
}
#: On iCubGazeboV2_5 (no drives: Gazebo's links alone).
ON_GAZEBO = (*GAZEBO, "balancing.drive_inertia=none")


def _authors(
    key: str, scenario: str, overrides: tuple[str, ...] = (), model: str = ""
) -> Reproduction:
    setup = "one foot" if "one_foot" in scenario else "two feet"
    law = "classical (15)" if scenario.endswith("classical") else "Lemma 2"
    return Reproduction(
        key,
        "",
        f"{setup}, {law}",
        "grows" if scenario.endswith("classical") else "bounded",
        scenario,
        overrides,
        model or "shipped model, drives in the robot only (drive_inertia: plant)",
        needs="iCubGazeboV2_5.urdf" if model else "",
    )


GAZEBO_MODEL = "iCubGazeboV2_5, no drives"
#: The authors' configuration (their gains, law, QP, fallback, period, postures) on the
#: shipped model and on iCubGazeboV2_5.
AUTHORS = (
    _authors("authors_one_foot", "balancing_one_foot_authors"),
    _authors("authors_one_foot_classical", "balancing_one_foot_authors_classical"),
    _authors(
        "authors_one_foot_2cm",
        "balancing_one_foot_authors",
        ("balancing.reference.amplitude_m=0.02",),
    ),
    _authors(
        "authors_one_foot_classical_2cm",
        "balancing_one_foot_authors_classical",
        ("balancing.reference.amplitude_m=0.02",),
    ),
    _authors("authors_two_feet", "balancing_two_feet_contact_authors"),
    _authors("authors_two_feet_classical", "balancing_two_feet_contact_authors_classical"),
    _authors(
        "authors_two_feet_keep_last",
        "balancing_two_feet_contact_authors",
        ("balancing.contact.qp_fallback=keep_last",),
    ),
    _authors(
        "authors_one_foot_gazebo",
        "balancing_one_foot_authors",
        (*ON_GAZEBO, GAZEBO_ONE_FOOT_POSTURE),
        GAZEBO_MODEL,
    ),
    _authors(
        "authors_one_foot_classical_gazebo",
        "balancing_one_foot_authors_classical",
        (*ON_GAZEBO, GAZEBO_ONE_FOOT_POSTURE),
        GAZEBO_MODEL,
    ),
    _authors(
        "authors_two_feet_gazebo",
        "balancing_two_feet_contact_authors",
        (*ON_GAZEBO, ICUB_TWO_FEET_POSTURE),
        GAZEBO_MODEL,
    ),
    _authors(
        "authors_two_feet_classical_gazebo",
        "balancing_two_feet_contact_authors_classical",
        (*ON_GAZEBO, ICUB_TWO_FEET_POSTURE),
        GAZEBO_MODEL,
    ),
)


#: Every row of both tables.
ALL_ROWS = (*ROWS, *AUTHORS)


def loop_eigenvalue(results: dict, variant: str, feet: int) -> float | None:
    """The largest real part of the scenario's linearised loop (1/s): on one foot, or the
    closed chain of two."""
    law = results.get("stability", {}).get(variant, {})
    if feet == 2:
        law = law.get("two_feet", {})
    value = law.get("max_real_part")
    return None if value is None else round(float(value), 4)


def nonlinear_bound(results: dict, amplitude_m: float, variant: str) -> float | None:
    """The least joint motion (rad) any law can have for the scenario's CoM amplitude
    (``stability.forced_response``'s nonlinear bound)."""
    bounds = results.get("stability", {}).get("forced_response", {})
    bound = bounds.get("lower_bound_joint_error_norm_rad", {}).get(f"{amplitude_m:g} m", {})
    value = bound.get("nonlinear", {}).get(variant)
    return None if value is None else round(float(value), 4)


def measure(logs: dict, summary: dict, section: Any = None) -> dict:
    """What the tables show of a run: its status and end, the per-period peak of |q~|
    (first, last, growth), the largest |H~| after 2 s, the largest CoM error after 5 s,
    the limit counts and the QP's failed ticks; with the balancing ``section``, the
    nonlinear bound on the swing, the linearised loop's largest real part and, on the
    ground, the soles' largest slip (m) and roll (rad)."""
    t = logs["time"]
    results = summary["results"]
    extra = {}
    if section is not None:
        extra = {
            "nonlinear_bound_rad": nonlinear_bound(
                results, section.reference.amplitude_m, section.variant
            ),
            "max_real_part": loop_eigenvalue(results, section.variant, len(section.feet)),
            "sole_slip_m": round(results["max_sole_displacement_m"], 6)
            if section.setup == "contact"
            else None,
            "sole_roll_rad": round(results["max_sole_rotation_rad"], 6)
            if section.setup == "contact"
            else None,
        }
    H = np.linalg.norm(logs["momentum_error"], axis=1)
    peaks = results.get("joint_error_period_peaks_rad", [])
    com_error = np.linalg.norm(logs["com_position"] - logs["com_reference"][:, 0:3], axis=1)
    late = t > 5.0
    failure = summary.get("failure") or {}
    return {
        "status": summary["status"],
        "simulated_s": round(float(summary["simulated_s"]), 3),
        "ended_at_s": round(float(failure["time_s"]), 3) if "time_s" in failure else None,
        "first_peak_rad": round(peaks[1], 4) if len(peaks) > 1 else None,
        "last_peak_rad": round(peaks[-1], 4) if peaks else None,
        "peak_growth": round(results["joint_error_peak_growth"], 4)
        if "joint_error_peak_growth" in results
        else None,
        "max_joint_error_rad": round(results["joint_error_norm_max_rad"], 4),
        "max_momentum_error_after_2s": round(float(H[t > 2.0].max()), 5)
        if (t > 2.0).any()
        else None,
        "max_com_error_after_5s_m": round(float(com_error[late].max()), 5) if late.any() else None,
        "joint_limit_samples": results.get("joint_limit_samples", 0),
        "saturated_torque_samples": results.get("saturated_torque_samples", 0),
        "qp_failures": results.get("qp_failures", 0),
        **extra,
    }


def verdict(row: Reproduction, m: dict) -> str:
    """Whether the run "reproduces" the row's claim or "does not reproduce" it: the
    momentum error under 0.1 after 2 s; the peak growing by ``GROWING``, or the run ending
    after 10 s (the growth unbounded; a run lost sooner failed at once, it did not grow);
    bounded within ``BOUNDED`` over a run that ended ``ok``."""
    judged: dict[str, Callable[[dict], bool]] = {
        "momentum converges": lambda m: (
            m["max_momentum_error_after_2s"] is not None and m["max_momentum_error_after_2s"] < 0.1
        ),
        "grows": lambda m: (
            (m["peak_growth"] or 0) >= GROWING
            or (m["status"] != "ok" and (m["ended_at_s"] or 0) >= 10.0)
        ),
        "bounded": lambda m: m["status"] == "ok" and (m["peak_growth"] or math.inf) <= BOUNDED,
    }
    return "reproduces" if judged[row.claim](m) else "does not reproduce"


def resolved_overrides(row: Reproduction, models: Path) -> list[str]:
    return [o.replace("{models}", str(models)) for o in row.overrides]


def measure_folder(run_dir: Path) -> dict:
    """The measurements of a finished run's folder (``core.run.load_run``)."""
    from drake_flight.core.run import load_run

    scenario, summary, logs, _ = load_run(run_dir)
    return measure(logs, summary, scenario.section)


def run_row(row: Reproduction, out_root: Path, models: Path) -> dict:
    """Run ``row`` into ``out_root/<key>`` (log and summary) and return its measurements."""
    from drake_flight.core.config import load_scenario
    from drake_flight.core.errors import interruption_from
    from drake_flight.core.run import run

    scenario = load_scenario(row.scenario, resolved_overrides(row, models))
    out = Path(out_root) / row.key
    summary = run(
        scenario=scenario, out_dir=out, progress=False, log=lambda *a, **k: None, outputs=("log",)
    )
    if summary["status"] == "interrupted":  # a signal: the batch stops here, as a sweep
        raise interruption_from((summary.get("failure") or {}).get("cause", ""))
    return measure_folder(out)


def _cell(value: Any, unit: str = "") -> str:
    return "—" if value is None else f"{value:g}{unit}"


def describe(row: Reproduction, m: dict | None) -> str:
    """The measured cell: status (and when it ended), the peak's first and last period
    and growth, and the counts; or why the row was not run."""
    if m is None:
        return f"not run here (needs `{row.needs}`)"
    ended = "" if m["status"] == "ok" else f" at {m['ended_at_s']:g} s"
    parts = [f"`{m['status']}`{ended}"]
    if row.claim == "momentum converges":
        parts.append(f"max \\|H̃\\| after 2 s {_cell(m['max_momentum_error_after_2s'])}")
    if m["peak_growth"] is not None:
        parts.append(
            f"peak {_cell(m['first_peak_rad'])} → {_cell(m['last_peak_rad'])} rad "
            f"(×{m['peak_growth']:.3f})"
        )
    else:
        parts.append(f"max \\|q̃\\| {_cell(m['max_joint_error_rad'])} rad")
    if row.key.startswith("fig6"):
        parts.append(f"max CoM error after 5 s {_cell(m['max_com_error_after_5s_m'])} m")
    parts.append(
        f"limit / saturated / QP-failed samples {m['joint_limit_samples']} / "
        f"{m['saturated_torque_samples']} / {m['qp_failures']}"
    )
    return "; ".join(parts)


def markdown(measurements: dict) -> str:
    """The reproduction table from ``measurements`` ({key: measurements or None})."""
    lines = [
        "| figure | the paper's setup and claim | configuration here | command | measured | |",
        "|---|---|---|---|---|---|",
    ]
    for row in ROWS:
        m = measurements.get(row.key)
        judged = "—" if m is None else verdict(row, m)
        lines.append(
            f"| {row.figure} | {row.paper_setup}: {row.claim} | {row.configuration} | "
            f"`{row.command()}` | {describe(row, m)} | {judged} |"
        )
    return "\n".join(lines) + "\n"


def authors_markdown(measurements: dict) -> str:
    """The authors'-configuration table from ``measurements``."""
    lines = [
        "| run | model | command | status | peak \\|q̃\\| / nonlinear bound (rad) "
        "| largest real part (1/s) | joint-limit / saturated / QP-failed samples "
        "| sole slip (m) / roll (rad) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in AUTHORS:
        m = measurements.get(row.key)
        if m is None:
            cells = [f"not run here (needs `{row.needs}`)"] + ["—"] * 4
        else:
            ended = "" if m["status"] == "ok" else f" at {m['ended_at_s']:g} s"
            slip = (
                "—"
                if m.get("sole_slip_m") is None
                else f"{m['sole_slip_m']:.2g} / {m['sole_roll_rad']:.2g}"
            )
            cells = [
                f"`{m['status']}`{ended}",
                f"{m['max_joint_error_rad']:.3g} / {_cell(m.get('nonlinear_bound_rad'))}",
                _cell(m.get("max_real_part")),
                f"{m['joint_limit_samples']} / {m['saturated_torque_samples']} / "
                f"{m['qp_failures']}",
                slip,
            ]
        lines.append(
            f"| {row.paper_setup} | {row.configuration} | `{row.command()}` | "
            + " | ".join(cells)
            + " |"
        )
    return "\n".join(lines) + "\n"


#: The page's markers around each generated table, and what writes it.
TABLES = {
    "reproduction": markdown,
    "authors": authors_markdown,
}


def with_tables(page: str, measurements: dict) -> str:
    """``page`` with the text between each table's markers (``<!-- NAME table: start
    -->``, ``<!-- NAME table: end -->``) replaced by the table."""
    for name, table in TABLES.items():
        start, end = f"<!-- {name} table: start -->", f"<!-- {name} table: end -->"
        head, rest = page.split(start)
        _, tail = rest.split(end)
        page = f"{head}{start}\n{table(measurements)}{end}{tail}"
    return page


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="runs/reproduction", help="run folders' parent")
    parser.add_argument(
        "--models", default="", help="folder of the iCub URDFs not shipped (iCubGazeboV2_5.urdf)"
    )
    parser.add_argument("--only", nargs="*", default=None, help="row keys to run")
    parser.add_argument("--json", default="", help="measurements file to update")
    parser.add_argument("--page", default="", help="markdown page whose table to rewrite")
    parser.add_argument(
        "--measure-only", action="store_true", help="measure the run folders in --out again"
    )
    args = parser.parse_args(argv)
    models = Path(args.models).resolve() if args.models else None
    stored_file = Path(args.json) if args.json else None
    stored = json.loads(stored_file.read_text()) if stored_file and stored_file.exists() else {}
    by_command: dict[str, dict] = {}
    for row in ALL_ROWS:
        if args.only is not None and row.key not in args.only:
            continue
        if row.needs and (models is None or not (models / row.needs).exists()):
            print(f"{row.key}: skipped (needs {row.needs} in --models)")
            stored.setdefault(row.key, None)
            continue
        command = row.command()  # rows that share a run (Figs. 1 and 2) run it once
        if args.measure_only:
            m = measure_folder(Path(args.out) / row.key)
        else:
            m = by_command.get(command) or run_row(row, Path(args.out), models or Path("."))
        by_command[command] = stored[row.key] = m
        print(f"{row.key}: {describe(row, m)} -> {verdict(row, m)}", flush=True)
        if stored_file:  # after each row: a long batch keeps what it measured
            stored_file.write_text(json.dumps(stored, indent=1) + "\n")
    if args.page:
        page = Path(args.page)
        page.write_text(with_tables(page.read_text(), stored))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
