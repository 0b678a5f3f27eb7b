"""The in-C step loop's handle (:mod:`auvnav.cosim.steploop`): one host over all the components
of a run when every FMU is native (no Python inside), stepping them a chunk at a time with the
same calls in the same order as the Python loop. It drives the instances the FMU hosts
(:mod:`.fmi2`, :mod:`.fmi3`) have instantiated and initialized; they release them."""

from __future__ import annotations

from .. import steploop


class CLoop:
    """``step(t0, h, k, n, jacobi) -> (rows, failure)``: steps k .. k + n - 1 of every component,
    rows one per communication point holding ``(outputs..., inputs...)`` flattened, failure None
    or (component index, FMI call name)."""

    def __init__(self, loop: steploop.Loop):
        self._loop = loop

    @classmethod
    def over(cls, components, outs: list, ins: list) -> "CLoop | None":
        """The C loop over the initialized ``components`` (each with ``host``, ``inputs``,
        ``input_sources``, ``outputs``), from their outputs and inputs at the start time; None
        when one of them is not native or the loop cannot be compiled (the Python loop runs)."""
        if not components:
            return None
        from ..native import GENERATION_TOOL

        if not all((c.host.model_description.generationTool or "") == GENERATION_TOOL for c in components) \
                or not steploop.available():
            return None
        return cls(steploop.Loop([(*c.host.c_handle(), [p.vr for p in c.inputs], c.input_sources,
                                   [p.vr for p in c.outputs], outs[ci], ins[ci]) for ci, c in enumerate(components)]))

    def restart(self, components, outs: list, ins: list) -> None:
        """The same loop for another run of the same ``components`` (as :meth:`over` took them):
        their instances now, and their outputs and inputs at the start time."""
        self._loop.restart([c.host.c_handle() for c in components], outs, ins)

    def step(self, t0: float, h: float, k: int, n: int, jacobi: bool):
        return self._loop.run(t0, h, k, n, jacobi)
