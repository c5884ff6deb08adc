"""What a step method declares.

A step method is one module of this package that defines ``METHOD``, a :class:`Method`. Its
stepping is a compiled kernel of fcomp/sim (kernel.py, events.py); what the rest of fcomp
needs to know of it (which kernel runs it, what it does with the bristle state, whether it
locates switching instants) is declared here, once, and the parameters' relevance
(fcomp.model.relevance), the kernel's choice (fcomp.sim.simulate.kernel_entry), the warm-up
(fcomp.sim.warm), the specialisation (fcomp.sim.specialise) and the sweep's cost estimate
(fcomp.sweep.backends) read it.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Method:
    """One step method of the closed loop (``solver.method``), declared once, in its own
    module.

    - ``kernel``: the name of the compiled kernel that runs it, the name of the method it
      was written for: "rk4" (fcomp/sim/kernel.py, which branches on the method's code) or
      "rk4_events" (fcomp/sim/events.py);
    - ``exact_bristle``: whether a bristle state (LuGre's z, eq. 68; Dahl's) is advanced by
      its exact exponential solution over a step, the velocity held, rather than as a state
      of the RK4 update;
    - ``locates_events``: whether it steps to the switching instants it locates (sticking
      as a mode, the delay line a history with kinks, fcomp.sim.events): then
      ``measurement.interp`` does not act (the history is interpolated between its
      breakpoints by its own rule) and ``friction.rest_velocity`` does, for a model that
      sticks.
    """

    name: str  # the config's solver.method, and the module's name
    code: int  # the kernel's integer code; never reused, never renumbered
    uses: tuple[str, ...]  # solver.* parameters it reads besides step and horizon
    law: str  # what it computes
    kernel: str
    exact_bristle: bool
    locates_events: bool
