"""The one-scan smoothing filter (Appendix D, FILTXY.m).

A moving average over N samples written as the recursion

    y[n] = y[n-1] + (x[n] - x[n-N]) / N

with the window filled with the initial estimate. N = 400 is one scan; it removes the raw
estimate's staircase and lags by about N Ts / 2 = 4.5 s.
"""

from __future__ import annotations


class MovingAverage:
    """FILTXY.m for one coordinate."""

    def __init__(self, window: int, initial: float):
        if not (isinstance(window, int) and window >= 1):
            raise ValueError(f"window must be an integer >= 1, got {window!r}")
        self.window = window
        self._buf = [float(initial)] * window
        self._i = 0
        self.value = float(initial)

    def update(self, x: float) -> float:
        old = self._buf[self._i]
        self._buf[self._i] = x
        self._i = (self._i + 1) % self.window
        self.value += (x - old) / self.window
        return self.value

    def get_state(self) -> dict:
        return {"buf": list(self._buf), "i": self._i, "value": self.value}

    def set_state(self, state: dict) -> None:
        self._buf = list(state["buf"])
        self._i = state["i"]
        self.value = state["value"]


class TrackSmoother:
    """FILTXY.m on both coordinates of the estimate."""

    def __init__(self, window: int, x0: float, y0: float):
        self.fx = MovingAverage(window, x0)
        self.fy = MovingAverage(window, y0)

    @property
    def x(self) -> float:
        return self.fx.value

    @property
    def y(self) -> float:
        return self.fy.value

    def update(self, x: float, y: float) -> None:
        self.fx.update(x)
        self.fy.update(y)

    def get_state(self) -> dict:
        return {"x": self.fx.get_state(), "y": self.fy.get_state()}

    def set_state(self, state: dict) -> None:
        self.fx.set_state(state["x"])
        self.fy.set_state(state["y"])


DEFAULTS = {"window": 400}
