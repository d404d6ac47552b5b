"""Steering a run live from Meshcat: sliders and buttons as a discrete input block.

``OperatorInputs`` samples the operator's controls every ``period_s`` into discrete state
(one entry per slider; a click count and the time of the last click per button) and
offers them as one logged ``controls`` port plus named outputs that a paper derives from
them (a reference position, a rotor mask, a push force, ...). The controls come from a
``MeshcatControls`` source (live) or a ``RecordedControls`` source (a run's logged
``operator_controls``): replaying the log gives the same discrete updates, so an
interactive session is reproducible from its run folder.

Also here: ``SessionButtons`` (pause/resume and stop-and-save, polled by the simulation
loop) and ``LivePanel`` (the live plot). An operator's failed rotors and jets go through the
papers' fault blocks (``RotorFaults``, ``JetFaults``) as their ``operator_mask``.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_flight.core.figures import save_figure

#: How often the operator's controls are read (s).
CONTROL_PERIOD_S = 0.02
#: The "last click" time of a button never pressed (s).
NEVER = -1e9


@dataclass(frozen=True)
class Slider:
    """A Meshcat slider; ``name`` is its label and carries the unit, e.g. "p_r x [m]"."""

    name: str
    min: float
    max: float
    step: float
    value: float


@dataclass(frozen=True)
class Button:
    """A Meshcat button; outputs see its click count and the time of its last click."""

    name: str


class MeshcatControls:
    """Reads sliders and buttons from a live Meshcat (adds them on construction)."""

    def __init__(self, meshcat, controls):
        self.meshcat = meshcat
        for c in controls:
            if isinstance(c, Slider):
                meshcat.AddSlider(c.name, c.min, c.max, c.step, c.value)
            else:
                meshcat.AddButton(c.name)

    def read(self, controls, t, previous):
        """New control state from the browser (click times move on a new click)."""
        state = previous.copy()
        i = 0
        for c in controls:
            if isinstance(c, Slider):
                state[i] = self.meshcat.GetSliderValue(c.name)
                i += 1
            else:
                clicks = self.meshcat.GetButtonClicks(c.name)
                if clicks != state[i]:
                    state[i], state[i + 1] = clicks, t
                i += 2
        return state


class RecordedControls:
    """Replays a logged ``operator_controls`` signal (``time`` (N,), ``values`` (N, k)).

    A logger samples the state before the updates at its own time, so the value set by
    the update at t is the first sample after t."""

    def __init__(self, time, values):
        self.time, self.values = np.asarray(time, float), np.asarray(values, float)

    def read(self, controls, t, previous):
        i = int(np.searchsorted(self.time, t + 1e-9, side="right"))
        return self.values[min(i, len(self.values) - 1)].copy()


def recorded_operator(log):
    """The ``operator`` (``make_source(controls)``) of a build or simulate that replays
    the controls an interactive run logged (``log``: its ``log.npz`` dict; ``KeyError``
    without ``operator_controls``)."""
    recorded = RecordedControls(log["time"], log["operator_controls"])
    return lambda controls: recorded


class OperatorInputs(LeafSystem):
    """Operator controls as discrete state, sampled every ``period_s`` from ``source``.

    Output ports: ``controls`` (the state: slider values in their units, per button its
    click count and last click time in s) and one port per ``outputs`` entry,
    ``{name: (size, fn(values, t) -> vector)}`` where ``values`` maps each control's name
    to its value (a slider) or to (clicks, last click time) (a button)."""

    def __init__(self, *, controls, source, outputs, period_s=CONTROL_PERIOD_S):
        super().__init__()
        self.controls, self.source = tuple(controls), source
        initial = []
        for c in self.controls:
            initial += [c.value] if isinstance(c, Slider) else [0.0, NEVER]
        self._state = self.DeclareDiscreteState(np.array(initial, float))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("controls", self._state)
        for name, (size, fn) in outputs.items():
            self.DeclareVectorOutputPort(
                name,
                size,
                lambda context, out, fn=fn: out.SetFromVector(
                    fn(self.values(context), context.get_time())
                ),
            )

    def values(self, context):
        """{control name: slider value, or (clicks, last click time)} in ``context``."""
        x = context.get_discrete_state(self._state).get_value()
        values, i = {}, 0
        for c in self.controls:
            if isinstance(c, Slider):
                values[c.name], i = float(x[i]), i + 1
            else:
                values[c.name], i = (int(x[i]), float(x[i + 1])), i + 2
        return values

    def _update(self, context, state):
        previous = context.get_discrete_state(self._state).get_value()
        state.set_value(self._state, self.source.read(self.controls, context.get_time(), previous))


def toggled(button_value):
    """A button used as a switch: on after an odd number of clicks."""
    return button_value[0] % 2 == 1


def pulse(button_value, t, duration_s):
    """True for ``duration_s`` after the button's last click."""
    return 0.0 <= t - button_value[1] < duration_s


class SessionButtons:
    """ "Pause / resume" and "Stop and save" buttons, polled by the simulation loop."""

    PAUSE, STOP = "Pause / resume", "Stop and save"

    def __init__(self, meshcat):
        self.meshcat = meshcat
        meshcat.AddButton(self.PAUSE, "Space")
        meshcat.AddButton(self.STOP)

    def paused(self):
        return self.meshcat.GetButtonClicks(self.PAUSE) % 2 == 1

    def stopped(self):
        return self.meshcat.GetButtonClicks(self.STOP) > 0


class LivePanel:
    """``path`` (a PNG) redrawn at most once per ``every_s`` of wall time with the key
    signals of a running simulation: ``panels`` is a list of (y label, fn(logs) -> (N,)
    or (N, k) array), plotted against ``logs["time"]``."""

    def __init__(self, path, panels, every_s=1.0):
        self.path, self.panels, self.every_s = path, list(panels), every_s
        self._last = -float("inf")  # wall clock of the last drawing: display, not state

    def maybe_draw(self, get_logs):
        import time

        now = time.monotonic()
        if now - self._last < self.every_s:
            return
        self._last = now
        self.draw(get_logs())

    def draw(self, logs):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(
            len(self.panels), 1, figsize=(6, 1.9 * len(self.panels)), sharex=True, squeeze=False
        )
        for ax, (label, fn) in zip(axes[:, 0], self.panels):
            ax.plot(logs["time"], fn(logs), lw=0.9)
            ax.set_ylabel(label, fontsize=8)
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xlabel("time [s]")
        save_figure(fig, self.path, dpi=80, tight=True)
