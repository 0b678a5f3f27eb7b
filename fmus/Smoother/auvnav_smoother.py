"""Smoother FMU: the one-scan moving average of the estimate (Appendix D, FILTXY.m).

A thin slave over :class:`auvnav.smoother.TrackSmoother`. The window is filled with the input
at initialization (the navigator's initial estimate, as FILTXY.m fills it with phat(:, 1)).
"""

from auvnav_slave import AuvnavSlave, declare_sample_period

from _auvnav_core.smoother import DEFAULTS, TrackSmoother


class Smoother(AuvnavSlave):
    """y[n] = y[n-1] + (x[n] - x[n-N]) / N on both coordinates."""

    author = "auvnav"
    description = "One-scan moving-average smoothing filter of the position estimate (thesis Appendix D)"
    publish = {"x": "x", "y": "y"}
    setup_inputs = ("x_in", "y_in")   # the window starts full of the first input
    step_rule = "refuse"     # the window counts samples: one per step (sample_period)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.integer("window", DEFAULTS["window"], min=1, description="Window length N in samples (400 = one scan)")
        declare_sample_period(self, "the time between the samples it averages, one per communication step (window * sample_period is the averaging time)")
        self.real("x_in", 0.0, causality="input", unit="ft", description="Raw estimate, x")
        self.real("y_in", 0.0, causality="input", unit="ft", description="Raw estimate, y")
        self.real("x", 0.0, causality="output", unit="ft", description="Smoothed estimate, x")
        self.real("y", 0.0, causality="output", unit="ft", description="Smoothed estimate, y")

    def make_core(self):
        return TrackSmoother(self.window, self.x_in, self.y_in)    # the window starts full of the first input

    def advance(self, t, h):
        self.core.update(self.x_in, self.y_in)
