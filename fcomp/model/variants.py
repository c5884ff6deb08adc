"""The other model choices of the paper, each declared once: its name and kernel code, the
parameters of its own section it reads, and its law.

These are the controller form and the delay interpolation, and (from
fcomp.model.observer_g, fcomp.model.sign, fcomp.model.reference, fcomp.model.predictor and
fcomp.model.method, which declare each in a module of its own, with its laws where it has
laws of its own, as fcomp.model.friction declares the friction laws) the observer function
g, the sign in the compensation, the reference signal, the velocity predictor and the step
method. The registry's names and codes (fcomp.model.registry)
and the rule of which parameters act on a run (fcomp.model.relevance) are derived from
these declarations. The laws are compiled in fcomp/sim/blocks/.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Observer functions g(v) of eqs. (3)-(4) / (32)-(33), one module each, with their laws
#: (fcomp.model.observer_g); each has g' in sector [0, inf].
from fcomp.model.observer_g import G_FUNCTIONS

#: The sign of v_hat in the compensation u_c + M a_hat sgn(v_hat) and in eq. (32), one
#: module each (fcomp.model.sign): the printed sgn, and two well-posed variants for a v_hat
#: near 0, whose sign no sensor resolves (docs/model.md, "The sign at 0").
from fcomp.model.sign import SIGNS

#: Step methods, one module each (fcomp.model.method), with the kernel that runs each:
#: the paper's ode4 over the whole state; RK4 with the bristle state advanced by its exact
#: exponential solution over the step (velocity held); or RK4 between switching instants
#: that are located and stepped to (sticking as a mode; fcomp.sim.events).
from fcomp.model.method import METHODS

#: Reference signals r(t) entering the reference filter H_p(s), eq. (67), one module each,
#: with their laws (fcomp.model.reference); each reads the amplitude besides its own
#: parameters.
from fcomp.model.reference import REFERENCES

#: Velocity predictors producing v_hat from the delayed measurement v_o (Figure 3), one
#: module each, with the coefficients they give the general structure
#: (fcomp.model.predictor).
from fcomp.model.predictor import PREDICTORS, Predictor


@dataclass(frozen=True)
class Variant:
    """One named choice of a block."""

    name: str
    code: int  # the kernel's integer code; never reused, never renumbered
    uses: tuple[str, ...]  # parameters of its section that it reads (besides the shared ones)
    law: str  # what it computes, with the paper's equation



#: Smith-predictor controller forms: step tracking eqs. (55)-(57), (61)-(63); ramp
#: tracking eqs. (58)-(60), (64)-(66); or no feedback at all, for friction experiments on
#: the mass alone (the reference r(t) is then the applied force u_c in N).
CONTROLLER_FORMS = (
    Variant("step", 0, (), "step tracking, eqs. (55)-(57), (61)-(63)"),
    Variant("ramp", 1, (), "ramp tracking, eqs. (58)-(60), (64)-(66)"),
    Variant("open_loop", 2, (), "no feedback: r(t) is the applied force [N]"),
)

#: How the fixed-step methods' delay line returns a delayed value between stored samples.
DELAY_INTERPS = (
    Variant("linear", 0, (), "linear (Simulink's Transport Delay)"),
    Variant("hermite", 1, (), "cubic Hermite with the stored derivatives: keeps RK4's order"),
)


def codes(variants) -> dict[str, int]:
    """name -> code of ``variants`` (declarations with a name and a code), after checking
    that the codes are distinct."""
    out = {v.name: v.code for v in variants}
    assert len(set(out.values())) == len(variants), f"two of {list(out)} share a code"
    return out


def uses(variants) -> dict[str, tuple[str, ...]]:
    """name -> the parameters each of ``variants`` reads."""
    return {v.name: v.uses for v in variants}


__all__ = ["Variant", "Predictor", "G_FUNCTIONS", "SIGNS", "PREDICTORS", "REFERENCES",
           "CONTROLLER_FORMS", "METHODS", "DELAY_INTERPS", "codes", "uses"]
