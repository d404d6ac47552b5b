"""Fault injection: each fault kind acts as stated, outcomes are honest statuses, and bad
fault entries are rejected naming the field."""

import numpy as np
import pytest

from drake_flight.core.config import load_scenario
from drake_flight.core.errors import ConfigError
from drake_flight.core.faults import Fault
from drake_flight.core.registry import get_paper
from drake_flight.core.run import run, run_status

HOVER = [
    "multirotor.ground=false",
    "multirotor.initial_position_m=[0, 0, 1]",
    "multirotor.controller.initial_force_fraction=1.0",
    "multirotor.phases=[{start_s: 0.0, reference_position_m: [0, 0, 1]}]",
]


def simulate(name, overrides, faults, duration_s):
    scenario = load_scenario(name, overrides)
    scenario.faults = faults
    paper = get_paper(scenario.paper)
    result = paper.simulate(scenario=scenario, duration_s=duration_s)
    return result, run_status(result, paper.tracking, scenario)


def position_error(logs):
    return np.linalg.norm(logs["position"] - logs["reference_position"], axis=1)


def test_octorotor_keeps_hovering_after_losing_a_rotor_when_told(tmp_path):
    summary = run(
        scenario=load_scenario("octorotor_rotor_loss"), out_dir=tmp_path / "r", progress=False
    )
    assert summary["status"] == "ok"
    logs = np.load(tmp_path / "r" / "log.npz")
    t, e = logs["time"], position_error(logs)
    assert e[t > 5.0].max() < 0.10  # |e_p| < 10 cm after the loss, every non-ideality on
    assert np.all(logs["applied_rotor_command"][t > 5.01, 0] == 0.0)
    assert np.all(logs["rotor_health"][t > 5.01, 0] == 0.0)
    assert np.all(logs["fault_active"][t < 4.99] == 0) and logs["fault_active"][-1, 0] == 1
    assert summary["configuration"]["faults"][0]["kind"] == "rotor_off"


def test_octorotor_not_told_drifts_away():
    result, status = simulate(
        "octorotor_rotor_loss", [], [Fault(time_s=5.0, kind="rotor_off", target=1)], 15.0
    )
    # past run.limits' 3 m of position error (measured at 7.28 s) the run stops at the
    # next check (every 0.5 s), not at 15 s
    assert status["status"] == "tracking_lost"
    t_lost, t = status["failure"]["time_s"], result.logs["time"]
    assert 5.0 < t_lost < 15.0 and t[-1] - t_lost <= 0.5 + 1e-9
    assert position_error(result.logs)[-1] > 3.0


def test_hexarotor_losing_a_rotor_is_reported_not_silently_ok(tmp_path):
    summary = run(
        scenario=load_scenario("hexarotor_rotor_loss"), out_dir=tmp_path / "r", progress=False
    )
    assert summary["status"] == "failed"
    assert summary["failure"]["time_s"] == pytest.approx(5.0, abs=0.003)
    assert "Assumption 1" in summary["failure"]["cause"]
    # not told, it tumbles: tracking lost (tilt or position) after the loss
    _, status = simulate(
        "hexarotor_three_phase", HOVER, [Fault(time_s=2.0, kind="rotor_off", target=2)], 8.0
    )
    assert status["status"] in ("tracking_lost", "diverged")
    assert status["failure"]["time_s"] > 2.0


def test_rotor_efficiency_and_stuck_rotor():
    result, status = simulate(
        "octorotor_rotor_loss",
        ["run.duration_s=8"],
        [Fault(time_s=2.0, kind="rotor_efficiency", target=3, value=[0.5], controller_knows=True)],
        8.0,
    )
    logs, t = result.logs, result.logs["time"]
    assert status["status"] == "ok" and position_error(logs)[t > 2.0].max() < 0.10
    after = t > 2.01
    np.testing.assert_allclose(logs["rotor_health"][after, 2], 0.5)
    assert np.all(logs["rotor_health"][after][:, [0, 1, 3]] == 1.0)
    stuck = 400.0
    result, _ = simulate(
        "octorotor_rotor_loss",
        [],
        [Fault(time_s=1.0, kind="rotor_stuck", target=4, value=[stuck], duration_s=0.5)],
        3.0,
    )
    logs, t = result.logs, result.logs["time"]
    during = (t >= 1.0) & (t < 1.5)
    assert np.all(logs["applied_rotor_command"][during, 3] == stuck**2)
    assert np.all(logs["applied_rotor_command"][t >= 1.51, 3] != stuck**2)


def test_jet_capped_at_half_with_and_without_the_qp_knowing():
    """Foot jet 3 capped at 50 N from 1 s. Not told, the controller's thrust state (the
    command, before the fault block) rises past the cap while the plant gets exactly
    min(T, cap); told, the QP and the integrator keep the command within the cap, and the
    CoM tracks better than untold."""
    cap, final_error = 0.5 * 100.0, {}
    for knows in (False, True):
        result, status = simulate(
            "flying_humanoid_sim1",
            [],
            [Fault(time_s=1.0, kind="jet_cap", target=3, value=[0.5], controller_knows=knows)],
            3.0,
        )
        logs, t = result.logs, result.logs["time"]
        after = t > 1.0
        commanded, applied = logs["thrust"][after, 2], logs["applied_thrust"][after, 2]
        np.testing.assert_array_equal(applied, np.minimum(commanded, cap))  # the plant's input
        if knows:
            assert commanded.max() <= cap + 1e-6
            np.testing.assert_allclose(logs["max_thrust"][after, 2], cap)
        else:
            assert commanded.max() > cap + 10.0  # it asks for more than the jet gives
        e_c = np.linalg.norm(logs["com_position"] - logs["com_reference"], axis=1)
        final_error[knows] = e_c[-1]
    assert final_error[True] < 0.5 * final_error[False], final_error


def test_push_on_the_balancer_small_survives_large_does_not():
    small, status = simulate(
        "balancing_two_feet_contact_stable",
        [],
        [Fault(time_s=0.5, kind="push", value=[0.0, 40.0, 0.0], duration_s=0.1)],
        3.0,
    )
    t = small.logs["time"]
    assert status["status"] == "ok"
    pushed = np.abs(small.logs["base_force"][:, 4] - 40.0) < 1e-9  # v[4]: base y
    assert 0.09 <= np.ptp(t[pushed]) + 0.01 <= 0.11
    _, status = simulate(
        "balancing_two_feet_contact_stable",
        [],
        [Fault(time_s=0.5, kind="push", value=[0.0, 2000.0, 0.0], duration_s=0.1)],
        3.0,
    )
    assert status["status"] != "ok"


def test_sensor_dropout_holds_the_measurement():
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from drake_flight.core.faults import with_dropout

    builder = DiagramBuilder()
    ramp = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.array([[0.0, 1.0]])))
    )
    held = with_dropout(
        builder,
        ramp.get_output_port(),
        [Fault(time_s=0.3, kind="sensor_dropout", duration_s=0.2)],
        0.01,
    )
    log = LogVectorOutput(held, builder, 0.01)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    data = log.FindLog(simulator.get_context())
    t, y = data.sample_times(), data.data()[0]
    window = (t > 0.305) & (t < 0.495)
    assert np.ptp(y[window]) == 0.0 and y[window][0] == pytest.approx(0.29, abs=0.011)
    np.testing.assert_allclose(y[t > 0.51], t[t > 0.51], atol=1e-12)  # live again
    _, status = simulate(
        "hexarotor_three_phase",
        HOVER,
        [Fault(time_s=2.0, kind="sensor_dropout", duration_s=0.1)],
        5.0,
    )
    assert status["status"] == "ok"  # a 0.1 s dropout in hover is survived


@pytest.mark.parametrize(
    "fault,field,expected",
    [
        ({"time_s": 1, "kind": "rotor_of", "target": 1}, "faults[0].kind", "rotor_off"),
        ({"time_s": 1, "kind": "rotor_off", "target": 7}, "faults[0].target", "1..6"),
        ({"time_s": 1, "kind": "rotor_off"}, "faults[0].target", "1..6"),
        ({"time_s": -1, "kind": "rotor_off", "target": 1}, "faults[0].time_s", ">= 0"),
        ({"time_s": 1, "kind": "rotor_stuck", "target": 1}, "faults[0].value", "rad/s"),
        (
            {
                "time_s": 1,
                "kind": "rotor_stuck",
                "target": 1,
                "value": [300],
                "controller_knows": True,
            },
            "faults[0].controller_knows",
            "cannot be told",
        ),
        (
            {"time_s": 1, "kind": "sensor_dropout", "duration_s": 0},
            "faults[0].duration_s",
            "positive duration",
        ),
        ({"time_s": 1, "kind": "push", "value": [1, 2, 3]}, "faults[0].kind", "rotor_off"),
        (
            {"time_s": 1, "kind": "rotor_off", "target": 1, "colour": "red"},
            "faults[0].colour",
            "one of the keys",
        ),
    ],
)
def test_bad_faults_name_the_field(fault, field, expected):
    import json

    with pytest.raises(ConfigError) as err:
        load_scenario("hexarotor_three_phase", [f"faults=[{json.dumps(fault)}]"])
    assert err.value.field == field
    assert expected in str(err.value)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name,survived_N,failed_N,how",
    [
        # the bisection's points (0-600 N, to 10 N) that the manual rounds to 103 / 112 N:
        # both laws are lost (base tilt or CoM error) at the next one
        ("balancing_two_feet_contact_classical", 103.125, 112.5, ("tracking_lost",)),
        ("balancing_two_feet_contact_stable", 103.125, 112.5, ("tracking_lost",)),
    ],
)
def test_largest_surviving_push_as_the_readme_states(name, survived_N, failed_N, how):
    """The manual's push table: each law survives its push and fails at the bisection's
    next point (< 10 N more), the way the table says."""
    from drake_flight.balancing.robustness import survives

    scenario = load_scenario(name, ["balancing.reference.amplitude_m=0.0"])
    assert survives(scenario, survived_N)[0]
    ok, status = survives(scenario, failed_N)
    assert not ok and status["status"] in how
