"""Figure helpers: labels from metric names, signals that are zero to rounding."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drake_flight.core.figures import readable, show_zero_to_rounding  # noqa: E402


def test_metric_names_become_labels_with_units():
    assert readable("final_position_error_m") == "final position error [m]"
    assert readable("peak_joint_error_rad") == "peak joint error [rad]"
    assert readable("max_torque_N_m") == "max torque [N m]"
    assert readable("status") == "status"


def test_rounding_noise_is_not_autoscaled_into_a_signal():
    fig, (noise, signal) = plt.subplots(2)
    t = np.linspace(0, 1, 50)
    for ax, y in ((noise, 1e-14 * np.sin(40 * t)), (signal, 0.1 * np.sin(4 * t))):
        ax.plot(t, y)
        show_zero_to_rounding(ax, y, 1e-9)
    assert noise.get_ylim() == (-1e-9, 1e-9)
    assert "zero to rounding" in noise.texts[0].get_text()
    assert signal.get_ylim()[1] > 0.09 and not signal.texts
    plt.close(fig)
