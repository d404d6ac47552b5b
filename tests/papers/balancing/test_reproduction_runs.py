"""A re-run of each row of the manual's reproduction tables (``balancing.reproduction``)
measures what is stored in ``docs/generated/balancing_reproduction.json`` (slow: 30 s
runs; a module of its own, so it runs beside the rest of the suite)."""

import json

import pytest
from paths import ICUB_MODELS, REPRODUCTION, needs

from drake_flight.balancing import reproduction


def stored():
    return json.loads(REPRODUCTION.read_text())


def close(measured, expected, key, rtol):
    a, b = measured[key], expected[key]
    if a is None or b is None:
        return a == b
    return abs(a - b) <= rtol * max(abs(b), 1e-3)


def runs():
    """The rows grouped by the run they share (Figs. 1 and 2 read one run)."""
    groups: dict[str, list] = {}
    for row in reproduction.ALL_ROWS:
        groups.setdefault(row.command(), []).append(row)
    return [
        pytest.param(
            rows,
            id="+".join(r.key for r in rows),
            marks=[needs(ICUB_MODELS / rows[0].needs)] if rows[0].needs else [],
        )
        for rows in groups.values()
    ]


@pytest.mark.slow
@pytest.mark.parametrize("rows", runs())
def test_a_rerun_measures_what_the_manual_says(rows, tmp_path):
    """Each run re-run gives its rows' stored status and verdicts and, to 2 % (across
    machines and versions the floating-point sums may differ; the runs are deterministic),
    the time a lost run ended, or an ok run's growth and peaks."""
    measured = reproduction.run_row(rows[0], tmp_path, ICUB_MODELS)
    for row in rows:
        expected = stored()[row.key]
        assert expected is not None, f"{row.key}: not measured (run reproduction --models)"
        assert measured["status"] == expected["status"], row.key
        assert reproduction.verdict(row, measured) == reproduction.verdict(row, expected)
        # a lost run is measured by when it was lost (how far it swung by then depends on
        # the last ticks of a fall, chaotic in the rounding); one that ended ok by its swing
        lost = expected["status"] != "ok"
        keys = ("ended_at_s",) if lost else ("peak_growth", "max_joint_error_rad", "last_peak_rad")
        for key in keys:
            assert close(measured, expected, key, 0.02), (
                row.key,
                key,
                measured[key],
                expected[key],
            )
