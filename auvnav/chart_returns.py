"""Which sonar returns off one true surface the navigator corrected on its chart (the modeled
map), the erroneous correction of thesis Fig. 3.8: an object the map does not have, near a wall
it has, pulls the estimate toward the wall. With map learning on (:mod:`auvnav.mapping`) a return
explained by a learned feature is corrected on that feature instead, and one off the chart not
at all; :func:`chart_corrections_run` tells the three apart, ping by ping, on an in-process
:class:`auvnav.pipeline.NavigationChain`.
"""

from __future__ import annotations

import numpy as np

#: what MapLearner.observe returns for a return no learned feature explains
_NOT_LEARNED = -1


def watch_chart_corrections(chain, surface: int) -> list[tuple[float, bool]]:
    """Instrument ``chain``'s navigator (its ``update``, and its learner's ``observe`` when it
    learns): the list returned gets, for every return off the true surface whose sonar code is
    ``surface`` (10 slot + wall, e.g. 20: world[2]), (time of the ping [s], whether the
    navigator corrected it on the chart: no learned feature explained it and the correction is
    > 0). The chain's numbers are those of an uninstrumented run, bit for bit."""
    nav, sonar = chain.navigator, chain.sonar
    seen, last, update = [], [_NOT_LEARNED], nav.update
    if nav.learner is not None:
        observe = nav.learner.observe

        def spy(*a):
            last[0] = observe(*a)
            return last[0]
        nav.learner.observe = spy

    def tracked(rng, bearing, speed, heading, dt):
        last[0] = _NOT_LEARNED
        update(rng, bearing, speed, heading, dt)
        if rng > 0.0 and sonar.surface == surface:
            seen.append((nav.pings * dt, last[0] == _NOT_LEARNED and nav.correction > 0.0))
    nav.update = tracked
    return seen


def chart_corrections_run(chain, surface: int, stop_time: float = 72.0, settled: float = 18.0):
    """Run ``chain`` to ``stop_time`` watching the returns off ``surface``
    (:func:`watch_chart_corrections`): (RMS of the navigator's x error over t >= ``settled`` [ft],
    the returns as (time, corrected on the chart), the chain)."""
    seen = watch_chart_corrections(chain, surface)
    r = chain.run(stop_time)
    m = r["time"] >= settled
    return float(np.sqrt(np.mean((r["navigator.x"][m] - r["vehicle.x"][m]) ** 2))), seen, chain
