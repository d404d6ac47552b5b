"""The signals both humanoid papers log and measure from a run: the CoM, joint positions
and the base pose from the logged plant state, the CoM tracking error, and the samples at
a joint limit or an effort limit."""

import numpy as np

from drake_flight.humanoid.plant import effort_limits, joint_limits


def humanoid_signals(raw, model):
    """The signals both humanoid papers log, from the raw loggers' arrays: ``state`` is
    taken out and ``com_position``, ``joint_position`` (controlled joints, rad),
    ``base_quaternion`` (w, x, y, z), ``base_position`` and the position part of
    ``com_reference`` are added; returns (logs, states (N, nq + nv)).
    ``model``: a humanoid model (``plant``, ``context``, ``model``, ``joint_q``)."""
    logs = dict(raw)
    x = logs.pop("state")
    logs["com_position"] = com_positions(model.plant, model.context, model.model, x)
    logs["com_reference"] = logs["com_reference"][:, 0:3]
    logs["joint_position"] = x[:, model.joint_q]
    logs["base_quaternion"], logs["base_position"] = x[:, 0:4], x[:, 4:7]
    return logs, x


def com_tracking_error(logs):
    """|c - r| (N,): distance (m) of the CoM from its reference, per logged sample."""
    return np.linalg.norm(logs["com_position"] - logs["com_reference"], axis=1)


def com_positions(plant, context, model_instance, states):
    """CoM (N, 3) of ``model_instance`` for each logged plant state (N, nq + nv)."""
    com = []
    for x in states:
        plant.SetPositionsAndVelocities(context, model_instance, x)
        com.append(plant.CalcCenterOfMassPositionInWorld(context, [model_instance]))
    return np.array(com)


def limit_counts(logs, plant, model, robot, margin_rad=1e-3):
    """({joint_limit_samples, saturated_torque_samples}, saturated, at_joint_limit):
    logged samples (at run.log_period_s) with a controlled joint within ``margin_rad``
    of a position limit, and with a joint torque at its actuator's effort limit, and the
    two per-sample masks."""
    lo, hi = joint_limits(plant, robot)
    q = logs["joint_position"]
    at_limit = np.any((q <= lo + margin_rad) | (q >= hi - margin_rad), axis=1)
    tau = logs.get("joint_torque")
    saturated = (
        np.zeros(len(q), bool)
        if tau is None
        else np.any(np.abs(tau) >= effort_limits(plant, model, robot) - 1e-9, axis=1)
    )
    counts = {
        "joint_limit_samples": int(at_limit.sum()),
        "saturated_torque_samples": int(saturated.sum()),
    }
    return counts, saturated, at_limit


#: Units of a centroidal momentum (linear, angular about the CoM) and of its rate.
MOMENTUM_UNITS = ("kg m/s",) * 3 + ("kg m^2/s",) * 3
WRENCH_UNITS = ("N",) * 3 + ("N m",) * 3


def humanoid_columns(built) -> dict:
    """CSV headers (``core.export``) of the signals both humanoid papers log."""
    from drake_flight.core.export import LINEAR_ANGULAR, WXYZ, XYZ, columns

    joints = built.robot.joint_names()
    return {
        "com_position": columns("com_position", XYZ, "m"),
        "com_reference": columns("com_reference", XYZ, "m"),
        "base_position": columns("base_position", XYZ, "m"),
        "base_quaternion": columns("base_quaternion", WXYZ, "1"),
        "joint_position": columns("joint_position", joints, "rad"),
        "joint_torque": columns("joint_torque", joints, "N m"),
        "momentum_error": columns("momentum_error", LINEAR_ANGULAR, MOMENTUM_UNITS),
        "qp_status": columns("qp_status", ["solved"], "1"),
        "qp_failures": columns("qp_failures", ["in_a_row", "total"], "count"),
    }
