"""``drake-flight compare``: runs of one paper side by side (e.g. a user's controller and the
paper's on the same experiment): a table of each run's controller, status and key results
(``compare.md``, ``compare.csv``), ``index.html`` linking the runs' figures and replays,
and ``compare.png``, the paper's main signals of every run on shared axes."""

import csv
import html
import io
import os
from pathlib import Path
from typing import Any

import numpy as np

from drake_flight.core.errors import ConfigError
from drake_flight.core.figures import save_figure
from drake_flight.core.folders import OwnedFolder, write_file
from drake_flight.core.registry import get_paper
from drake_flight.core.run import load_run
from drake_flight.core.sweep import flatten_metrics


def controller_name(summary: dict) -> str:
    """The controller a run ran: its slot's factory and parameters, or the paper's."""
    slot = (summary.get("configuration") or {}).get("controller")
    if not slot:
        return "the paper's"
    params = ", ".join(f"{k}={v}" for k, v in (slot.get("params") or {}).items())
    factory = slot["factory"].rsplit("/", 1)[-1]
    return f"{factory}({params})" if params else factory


def compare_runs(run_dirs: list[Path | str], out_dir: Path | str) -> list[dict]:
    """Write the comparison of ``run_dirs`` (single runs of one paper, each with its log)
    into ``out_dir`` (claimed as ``core.folders`` says); returns the table's rows.
    ``ConfigError`` for fewer than two runs, runs of different papers or a damaged one."""
    if len(run_dirs) < 2:
        raise ConfigError("RUN_DIR", "two run folders or more", len(run_dirs))
    runs = [(Path(d), *load_run(d)) for d in run_dirs]
    papers = {scenario.paper for _, scenario, *_ in runs}
    if len(papers) > 1:
        raise ConfigError(
            "RUN_DIR", "runs of one paper (their figures and metrics differ)", sorted(papers)
        )
    paper = get_paper(papers.pop())
    rows = []
    for folder, scenario, summary, _, _ in runs:
        metrics = flatten_metrics(summary.get("results"))
        rows.append(
            {
                "run": folder.name,
                "scenario": scenario.name,
                "controller": controller_name(summary),
                "status": summary.get("status"),
                "simulated_s": summary.get("simulated_s"),
                **{k: metrics.get(k) for k in paper.key_results},
                **{k: v for k, v in metrics.items() if k not in paper.key_results},
            }
        )
    shared = [k for k in rows[0] if all(k in r for r in rows)]
    rows = [{k: r[k] for k in shared} for r in rows]
    out = Path(out_dir)
    with OwnedFolder(out, "compare") as folder:
        folder.clear()
        write_file(out / "compare.csv", _csv(rows))
        write_file(out / "compare.md", _markdown(rows, paper.title))
        figure = _overlay(runs, paper, out / "compare.png")
        write_file(out / "index.html", _index(rows, runs, out, figure, paper.title))
    return rows


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return "" if value is None else str(value)


def _csv(rows: list[dict]) -> str:
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return text.getvalue()


def _markdown(rows: list[dict], title: str) -> str:
    keys = list(rows[0])
    lines = [f"# {title}: {len(rows)} runs", "", "| " + " | ".join(keys) + " |"]
    lines.append("|" + "---|" * len(keys))
    lines += ["| " + " | ".join(_cell(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _overlay(runs: list, paper: Any, path: Path) -> str | None:
    """The paper's main signals (its ``live_panels``) of every run on shared axes; the
    figure's name, or None for a paper without them."""
    if not paper.live_panels:
        return None
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        len(paper.live_panels),
        1,
        figsize=(8, 2.6 * len(paper.live_panels)),
        sharex=True,
        squeeze=False,
    )
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (folder, _, summary, logs, _) in enumerate(runs):
        color = colors[i % len(colors)]
        for ax, (label, signal) in zip(axes[:, 0], paper.live_panels):
            try:
                values = np.asarray(signal(logs), float).reshape(len(logs["time"]), -1)
            except KeyError:  # a controller without that optional signal
                continue
            for j in range(values.shape[1]):
                ax.plot(
                    logs["time"],
                    values[:, j],
                    color=color,
                    lw=1,
                    label=f"{folder.name}: {controller_name(summary)}" if j == 0 else None,
                )
            ax.set_ylabel(label)
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    save_figure(fig, path, dpi=90, tight=True)
    return path.name


def _index(rows: list[dict], runs: list, out: Path, figure: str | None, title: str) -> str:
    keys = list(rows[0])
    body = []
    for row, (folder, *_rest) in zip(rows, runs):
        links = [p for p in [folder / "replay.html", *sorted(folder.glob("*.png"))] if p.is_file()]
        anchors = " ".join(
            f'<a href="{html.escape(os.path.relpath(p.resolve(), out.resolve()))}">'
            f"{html.escape(p.stem)}</a>"
            for p in links
        )
        cells = "".join(f"<td>{html.escape(_cell(row[k]))}</td>" for k in keys)
        body.append(f"<tr>{cells}<td>{anchors}</td></tr>")
    header = "".join(f"<th>{html.escape(k)}</th>" for k in keys)
    image = f'<p><img src="{html.escape(figure)}" style="max-width:100%"></p>' if figure else ""
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{html.escape(title)}: comparison</title>
<style>body{{font:13px sans-serif}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:2px 6px}} th{{background:#eee}}</style></head><body>
<h3>{html.escape(title)}: {len(rows)} runs</h3>
<table><thead><tr>{header}<th>files</th></tr></thead><tbody>
{chr(10).join(body)}
</tbody></table>{image}</body></html>
"""
