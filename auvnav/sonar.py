"""The scanning sonar, a Tritech ST1000 (Appendix B, SONAR*.m).

The head turns at 40 deg/s relative to the vehicle (0.9 deg per Ts = 0.0225 s, one 360-deg scan
= 400 pings = 9 s) and starts at 0 deg. Each ping casts the beam's centre line against the true
world and returns the range to the first reflecting surface, with noise rho (1 + sigma_r n) and a
reported bearing head + sigma_b n. Nothing within [range_min, range_max] is no return, reported
as range 0 (the scripts used 500 or 50 as a sentinel; 0 sits below the 1 ft minimum range).

Bearing convention: relative to the vehicle's x-axis (Eq. 2.8-2.10: the navigator turns the sonar
vector into inertial axes with the compass heading). SONAR*.m stepped the head in inertial axes;
with a body-fixed head the scan pattern also turns with the vehicle, which is what the hardware does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .environment import SLOTS, Environment
from .noise import GaussianNoise

STREAM_RANGE = 21
STREAM_BEARING = 22


@dataclass(frozen=True)
class SonarParameters:
    range_min: float = 1.0
    range_max: float = 160.0
    scan_rate: float = 40.0        # deg/s
    head_start: float = 0.0        # deg
    range_noise: float = 0.0225    # relative; 0.01 in open water
    bearing_noise: float = 0.45    # deg

    def check(self) -> None:
        if not (0.0 <= self.range_min < self.range_max):
            raise ValueError(f"range_min/range_max must satisfy 0 <= range_min < range_max, got {self.range_min}, {self.range_max}")
        if not math.isfinite(self.scan_rate):
            raise ValueError(f"scan_rate must be finite, got {self.scan_rate}")
        for name in ("range_noise", "bearing_noise"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")


class ScanningSonar:
    """Pings the true world once per step and steps the head."""

    def __init__(self, world: Environment, params: SonarParameters = SonarParameters(), seed: int = 0):
        params.check()
        self.world = world
        self.params = params
        self.head = params.head_start % 360.0
        self.range_noise = GaussianNoise(seed, STREAM_RANGE)
        self.bearing_noise = GaussianNoise(seed, STREAM_BEARING)
        self.range = 0.0               # latest ping; 0 = no return (nothing pinged yet)
        self.bearing = self.head

    def true_range(self, x: float, y: float, theta_deg: float, head_deg: float) -> float:
        """Noise-free range along the beam, inf when it hits nothing."""
        return self.world.ray_cast(x, y, math.radians(theta_deg + head_deg))

    def ping(self, x: float, y: float, theta_deg: float) -> tuple[float, float]:
        """(range [ft], bearing [deg, body axes]) at the current head angle; range 0 = no return."""
        p = self.params
        rho = self.true_range(x, y, theta_deg, self.head)
        n_r = self.range_noise.next()
        n_b = self.bearing_noise.next()
        if p.range_min <= rho <= p.range_max:
            rng = rho * (1.0 + p.range_noise * n_r)
        else:
            rng = 0.0
        bearing = self.head + p.bearing_noise * n_b
        return rng, bearing

    def step(self, x: float, y: float, theta_deg: float, dt: float) -> None:
        """Ping at the current head angle (sets ``range``, ``bearing``), then turn the head."""
        self.range, self.bearing = self.ping(x, y, theta_deg)
        self.advance(dt)

    def advance(self, dt: float) -> None:
        """Turn the head by scan_rate * dt."""
        self.head = (self.head + self.params.scan_rate * dt) % 360.0

    def get_state(self) -> dict:
        return {"head": self.head, "ping": (self.range, self.bearing),
                "range": self.range_noise.get_state(), "bearing": self.bearing_noise.get_state()}

    def set_state(self, state: dict) -> None:
        self.head = state["head"]
        self.range, self.bearing = state["ping"]
        self.range_noise.set_state(state["range"])
        self.bearing_noise.set_state(state["bearing"])


    @classmethod
    def from_parameters(cls, p: dict) -> "ScanningSonar":
        """From the Sonar FMU's parameter names (docs/interfaces.md); missing names take DEFAULTS."""
        q = {**DEFAULTS, **p}
        world = Environment.from_slots(slots_from_parameters(q, "world"), "world")
        params = SonarParameters(q["range_min"], q["range_max"], q["scan_rate"], q["head_start"],
                                 q["range_noise"], q["bearing_noise"])
        return cls(world, params, int(q["seed"]))


def slots_from_parameters(q: dict, prefix: str):
    """[(kind, a, b, c, d)] from parameters named prefix[i].kind, prefix[i].a, ... (i = 1..8)."""
    return [tuple(q.get(f"{prefix}[{i}].{f}", 0) for f in ("kind", "a", "b", "c", "d")) for i in range(1, SLOTS + 1)]


def slot_defaults(prefix: str, environment: Environment) -> dict:
    """Parameter values prefix[i].kind/a/b/c/d for an environment."""
    out = {}
    for i, slot in enumerate(environment.to_slots(), 1):
        for f, v in zip(("kind", "a", "b", "c", "d"), slot):
            out[f"{prefix}[{i}].{f}"] = int(v) if f == "kind" else float(v)
    return out


POOL = Environment.from_slots([(4, 0.0, 0.0, 12.0, 12.0)], "world")

#: Defaults of the Sonar FMU's parameters: the 12 x 12 ft pool, ST1000 noise figures.
DEFAULTS = {**slot_defaults("world", POOL),
            **{k: getattr(SonarParameters, k) for k in ("range_min", "range_max", "scan_rate", "head_start",
                                                         "range_noise", "bearing_noise")},
            "seed": 1}
