"""Writing figures: margins given in inches instead of ``tight_layout``.

``tight_layout`` measures the text of every label and tick of a figure before it is
drawn, a pass that costs 0.1-0.4 s per figure (a third of a run's figure time). The
papers' figures have known labels, so ``save_figure`` lays them out with fixed margins
(inches, the same whatever the figure's size); figures whose y labels come from the user
(a sweep's metric names, a live panel's signals) ask for ``tight_layout``.
"""


def save_figure(
    fig,
    path,
    *,
    dpi=100,
    left=1.2,
    right=0.15,
    top=0.5,
    bottom=0.6,
    row_gap=0.25,
    column_gap=0.6,
    tight=False,
):
    """Write ``fig`` to ``path`` (PNG at ``dpi``, written whole: ``core.folders``) and
    close it. Margins and the gaps
    between rows and columns of its subplot grid in inches (room for two-line y labels,
    tick labels, the suptitle and the x label); ``tight``: ``tight_layout`` instead."""
    import matplotlib.pyplot as plt

    if tight:
        fig.tight_layout()
    else:
        width, height = fig.get_size_inches()
        rows, columns = fig.axes[0].get_subplotspec().get_gridspec().get_geometry()
        axes_height = (height - top - bottom - (rows - 1) * row_gap) / rows
        axes_width = (width - left - right - (columns - 1) * column_gap) / columns
        fig.subplots_adjust(
            left=left / width,
            right=1 - right / width,
            bottom=bottom / height,
            top=1 - top / height,
            hspace=row_gap / axes_height,
            wspace=column_gap / axes_width,
        )
    from drake_flight.core.folders import write_file

    try:
        write_file(path, lambda f: fig.savefig(f, dpi=dpi, format="png"))
    finally:
        plt.close(fig)


#: Name endings of logged metrics and their units, for labels ("..._rad" -> "[rad]").
UNIT_SUFFIXES = (
    ("_N_m", "N m"),
    ("_m_s", "m/s"),
    ("_rad_s", "rad/s"),
    ("_rad", "rad"),
    ("_deg", "deg"),
    ("_m", "m"),
    ("_s", "s"),
    ("_N", "N"),
)


def readable(name: str) -> str:
    """A metric or parameter name as a label: dots and underscores to spaces, a unit
    suffix to brackets ("final_position_error_m" -> "final position error [m]")."""
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix) and len(name) > len(suffix):
            return f"{readable(name[: -len(suffix)])} [{unit}]"
    return name.replace(".", " ").replace("_", " ")


def show_zero_to_rounding(ax, values, resolution: float) -> None:
    """A signal that is zero to rounding (every ``|values|`` below ``resolution``, in
    the axis' unit) drawn as what it is: the y range fixed at ±``resolution`` and a
    note with its largest magnitude, instead of autoscaled noise."""
    import numpy as np

    peak = float(np.nanmax(np.abs(values))) if np.size(values) else 0.0
    if peak < resolution:
        ax.set_ylim(-resolution, resolution)
        ax.text(
            0.01,
            0.92,
            f"zero to rounding (largest {peak:.1e})",
            transform=ax.transAxes,
            fontsize=8,
            va="top",
        )
