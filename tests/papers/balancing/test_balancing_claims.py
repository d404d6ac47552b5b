"""Nava et al. 2016's contrast, simulated (rigid and contact setups, 30 s, the paper's
5 cm / 0.3 Hz CoM sinusoid, q_j^d = q_j(0); both laws as printed: the classical one with
plain postural gains K_p^j = 10, K_d^j = 6.3, Lemma 2 with (23), the paper's Moore-Penrose
Lambda^+; the robot with its drives' reflected inertia).

Stated bounds, from the paper's claims. The 0.3 Hz reference makes the joints swing
periodically (peaks of 0.24 rad on one foot, 0.71 rad on two feet under Lemma 2), so the
drift is read stroboscopically, once per period (t = 10, 20, 30 s are whole periods), and
the periodic part by the peak over 10-20 s and 20-30 s. The momentum error is small after
the start (|H~| < 0.1 kg m/s after 2 s). Lemma 2's per-period error settles (within 5 mrad
from 10 s to 30 s, below 0.1 rad) and its swing repeats (20-30 s peak within 5 % of the
10-20 s one). On two feet, rigid or on the ground (the paper's Gazebo setup), the classical
law's per-period error grows, faster each period (Fig. 3; measured 0.070, 0.074, 0.081 rad
at 10, 20, 30 s); with the links' inertia alone and no postural damping it diverges within
12 s and loses tracking. On one foot with the drives' inertia the classical error does not
grow (0.0035 rad each period); Fig. 2's growth shows in continuous time on the links' inertia alone
(``balancing_one_foot_classical_continuous``: 0.0059, 0.0081, 0.0106 rad). On the ground
the soles stay put (< 1 mm, < 2 degrees) and the wrenches within (16b). The zero dynamics
themselves show after a kick (the last test, short: in the default suite).
"""

import numpy as np
import pytest
from paths import GENOVA04, needs

from drake_flight.balancing.diagram import simulate_balancing
from drake_flight.core.config import load_scenario


def run(name):
    result = simulate_balancing(scenario=load_scenario(name))
    assert result.failure is None, result.failure
    logs = result.logs
    t = logs["time"]
    H = np.linalg.norm(logs["momentum_error"], axis=1)
    assert H[t > 2].max() < 0.1
    assert np.all(logs["qp_status"][1:] == 1.0)
    e = logs["joint_error_norm"][:, 0]
    late, middle = e[t >= 20.0], e[(t >= 10.0) & (t < 20.0)]
    return {
        "e10": e[np.searchsorted(t, 10.0)],
        "e30": e[-1],
        "peak_10_20": middle.max(),
        "peak_20_30": late.max(),
        "logs": logs,
    }


def per_period(result):
    logs = result["logs"]
    t, e = logs["time"], logs["joint_error_norm"][:, 0]
    return [e[np.searchsorted(t, T)] if T < t[-1] else e[-1] for T in (10.0, 20.0, 30.0)]


@pytest.mark.slow
def test_one_foot_stable_settles_classical_does_not_grow_with_drive_inertia():
    classical, stable = run("balancing_one_foot_classical"), run("balancing_one_foot_stable")
    assert abs(stable["e30"] - stable["e10"]) < 5e-3
    assert stable["e30"] < 0.05
    assert abs(stable["peak_20_30"] - stable["peak_10_20"]) < 0.05 * stable["peak_10_20"]
    e10, e20, e30 = per_period(classical)
    assert max(abs(e20 - e10), abs(e30 - e10)) < 0.05 * e10  # no Fig. 2 in discrete time


@pytest.mark.slow
def test_fig_2_one_foot_classical_error_grows_in_continuous_time_on_the_links_inertia():
    """The paper's custom setup (continuous time, radau3 1e-6, the classical law with its
    damping, no drive inertia): |q~| grows every period, by over 20 % of its 10-s value
    per 10 s (measured 0.0059, 0.0081, 0.0106 rad); with the drives' inertia it does not
    (within 5 %; measured 0.0034 rad each period)."""
    links_only = run("balancing_one_foot_classical_continuous")
    e10, e20, e30 = per_period(links_only)
    assert e20 > 1.2 * e10 and e30 - e20 > 0.2 * e10
    driven = simulate_balancing(
        scenario=load_scenario(
            "balancing_one_foot_classical_continuous", ["balancing.drive_inertia=both"]
        )
    )
    assert driven.failure is None, driven.failure
    e10, e20, e30 = per_period({"logs": driven.logs})
    assert max(abs(e20 - e10), abs(e30 - e10)) < 0.05 * e10


@pytest.mark.slow
@pytest.mark.parametrize("setup", ["", "contact_"])
def test_two_feet_classical_drifts_stable_bounded_wrenches_feasible(setup):
    classical = run(f"balancing_two_feet_{setup}classical")
    stable = run(f"balancing_two_feet_{setup}stable")
    e10, e20, e30 = per_period(classical)  # Fig. 3: growing, faster each period
    assert e20 - e10 > 2e-3 and e30 - e20 > 1.2 * (e20 - e10)
    assert stable["e30"] < 0.1 and abs(stable["e30"] - stable["e10"]) < 5e-3
    assert abs(stable["peak_20_30"] - stable["peak_10_20"]) < 0.05 * stable["peak_10_20"]
    for result in (classical, stable):
        logs = result["logs"]
        wrench = logs["contact_wrench"][1:]
        motion = logs["sole_motion"]
        assert motion[:, 0::2].max() < 1e-3 and motion[:, 1::2].max() < np.radians(2)
        # The QP bounds the wrenches in sole axes; the logged ones are in world axes,
        # which the soles start aligned with and turn from by at most tilt (rad). OSQP
        # (eps 1e-6) meets the bounds to ~1e-6 x |wrench|: 1e-3 N, N m of slack.
        tilt = np.sin(motion[:, 1::2].max())
        for k in (0, 1):
            force, torque = wrench[:, 6 * k : 6 * k + 3], wrench[:, 6 * k + 3 : 6 * k + 6]
            # OSQP at an active CoP limit: ~1e-4 x |wrench| (measured 4e-5 N m at 106 N)
            slack_f = (tilt + 1e-4) * np.linalg.norm(force, axis=1) + 1e-3
            slack_t = (tilt + 1e-4) * np.linalg.norm(force, axis=1) + 1e-3
            f_z = force[:, 2]
            assert np.all(f_z >= 10.0 - slack_f)  # minimum normal force
            # the pyramid the QP enforces, inscribed in the cone mu = 0.5: each tangential
            # component within mu / sqrt 2 of f_z (the cone, |f_t| <= mu f_z, is looser)
            pyramid = 0.5 / np.sqrt(2)
            for i in (0, 1):
                assert np.all(np.abs(force[:, i]) <= pyramid * f_z + (1 + pyramid) * slack_f)
            half_sole = 0.5 * np.array([0.07, 0.15]) / 2  # CoP limits: half the sole
            for i in (0, 1):  # (tau_x, tau_y) <= (half width, half length) f_z
                assert np.all(np.abs(torque[:, i]) <= half_sole[i] * (f_z + slack_f) + slack_t)


@pytest.mark.slow
def test_two_feet_classical_diverges_on_the_links_inertia_without_damping():
    """What the drives' inertia and the postural damping hold back: on the links' inertia
    alone with K_d^j = 0 and a 1 ms period over a 1 ms plant (at 2 ms the light links are
    unstable at the period itself: the base tilts past 30 deg at 2.5 s) the classical law
    swings past 2.5 rad within 12 s and the run stops: the base tilts past run.limits
    (measured: 30.8 deg at 7.77 s; the time of a divergence moves with any rounding: 9.82 s
    before the balancer's t = 0 outputs were computed at initialisation)."""
    overrides = [
        "balancing.drive_inertia=none",
        "balancing.gains.posture_kd=[0.0]",
        "balancing.controller_period_s=0.001",
        "run.plant.time_step=0.001",
    ]
    result = simulate_balancing(scenario=load_scenario("balancing_two_feet_classical", overrides))
    assert result.failure is not None and result.failure.status == "tracking_lost"
    assert 4.0 < result.failure.time < 12.0 and "tilt" in result.failure.cause
    assert result.logs["joint_error_norm"][:, 0].max() > 2.5


def test_after_a_kick_lemma_2_returns_to_the_posture_the_classical_law_does_not():
    """The zero dynamics themselves (one foot, rigid, CoM held still, a joint-velocity kick
    at t = 0, 6 s): the classical law keeps the offset the kick leaves (above 15 % of the
    peak error all through 3-6 s; measured 100 %), Lemma 2 brings the joints back (below
    2 % of the peak; measured 0.08 %)."""
    errors = {}
    for variant in ("classical", "stable"):
        scenario = load_scenario(f"balancing_one_foot_kick_{variant}")
        result = simulate_balancing(scenario=scenario, duration_s=6.0)
        assert result.failure is None, result.failure
        t, e = result.logs["time"], result.logs["joint_error_norm"][:, 0]
        errors[variant] = (e.max(), e[t >= 3.0].min(), e[-1])
    peak, least_after_3, _ = errors["classical"]
    assert least_after_3 > 0.15 * peak
    peak, _, at_6 = errors["stable"]
    assert at_6 < 0.02 * peak


GENOVA_TWO_FEET = (
    "{l_knee: -0.3, r_knee: -0.3, l_hip_pitch: 0.15, r_hip_pitch: 0.15, "
    "l_ankle_pitch: -0.15, r_ankle_pitch: -0.15, l_shoulder_roll: 0.3, "
    "r_shoulder_roll: 0.3, l_elbow: 0.5, r_elbow: 0.5}"
)
# the CoM over the left sole (ankles and hips rolled 0.2 rad), the right foot lifted 2 cm:
# the stance ankle's torque then fits iCubGenova04's 37 N m under the 5 cm sinusoid
GENOVA_ONE_FOOT = (
    "{l_knee: -0.3, r_knee: -0.6, l_hip_pitch: 0.15, r_hip_pitch: 0.45, "
    "l_ankle_pitch: -0.15, r_ankle_pitch: -0.15, l_shoulder_roll: 0.3, "
    "r_shoulder_roll: 0.3, l_elbow: 0.5, r_elbow: 0.5, l_ankle_roll: 0.2, "
    "l_hip_roll: -0.2, r_hip_roll: 0.2, r_ankle_roll: -0.2}"
)


def genova(posture):
    return [
        "balancing.robot=icub_genova04",
        f"balancing.robot_model_file={GENOVA04}",
        f"balancing.initial_joint_positions_rad={posture}",
    ]


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, overrides",
    [
        ("balancing_one_foot_stable", []),
        ("balancing_two_feet_stable", []),
        ("balancing_two_feet_contact_stable", []),
        pytest.param("balancing_one_foot_stable", genova(GENOVA_ONE_FOOT), marks=needs(GENOVA04)),
        pytest.param("balancing_two_feet_stable", genova(GENOVA_TWO_FEET), marks=needs(GENOVA04)),
        pytest.param(
            "balancing_two_feet_contact_stable", genova(GENOVA_TWO_FEET), marks=needs(GENOVA04)
        ),
    ],
)
def test_least_acceleration_swing_sits_on_the_nonlinear_bound(name, overrides):
    """Lemma 2 with the least-acceleration Lambda^+ under the 5 cm sinusoid: the swing's
    peak (5-10 s) is within 5 % of the least joint motion the exact kinematics allow with
    (22)'s integral held (measured 0.990-1.009 of it), inside the joint and torque limits;
    the linear bound is below it (by 10 % one foot, 38 % two feet)."""
    from drake_flight.balancing.stability import (
        balancing_loop,
        nonlinear_lower_bound,
        steady_state_lower_bound,
    )
    from drake_flight.humanoid.signals import limit_counts

    scenario = load_scenario(
        name, overrides + ["balancing.pseudo_inverse=least_acceleration", "run.duration_s=10"]
    )
    loop, *_ = balancing_loop(scenario)
    bound = nonlinear_lower_bound(loop, 0.05)["stable"]
    assert steady_state_lower_bound(loop, 0.05)["stable"] < 0.95 * bound
    result = simulate_balancing(scenario=scenario)
    assert result.failure is None, result.failure
    t, e = result.logs["time"], result.logs["joint_error_norm"][:, 0]
    assert e[t >= 5.0].max() == pytest.approx(bound, rel=0.05)
    counts, _, _ = limit_counts(
        result.logs, result.built.plant, result.built.model_instance, result.built.robot
    )
    assert counts == {"joint_limit_samples": 0, "saturated_torque_samples": 0}
