"""The other model choices of the paper, each declared once: its name and kernel code, the
parameters of its own section it reads, and its law.

These are the sign in the compensation, the velocity predictor, the controller form, the
step method and the delay interpolation, and (from fcomp.model.observer_g and
fcomp.model.reference, which declare each with its laws in a module of its own, as
fcomp.model.friction declares the friction laws) the observer function g and the
reference signal. The
registry's names and codes (fcomp.model.registry) and the rule of which parameters act on a
run (fcomp.model.relevance) are derived from these declarations. The laws are compiled in
fcomp/sim/blocks/.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

#: Observer functions g(v) of eqs. (3)-(4) / (32)-(33), one module each, with their laws
#: (fcomp.model.observer_g); each has g' in sector [0, inf].
from fcomp.model.observer_g import G_FUNCTIONS

#: Reference signals r(t) entering the reference filter H_p(s), eq. (67), one module each,
#: with their laws (fcomp.model.reference); each reads the amplitude besides its own
#: parameters.
from fcomp.model.reference import REFERENCES


@dataclass(frozen=True)
class Variant:
    """One named choice of a block."""

    name: str
    code: int  # the kernel's integer code; never reused, never renumbered
    uses: tuple[str, ...]  # parameters of its section that it reads (besides the shared ones)
    law: str  # what it computes, with the paper's equation


#: The sign of v_hat in the compensation u_c + M a_hat sgn(v_hat) and in eq. (32). The
#: printed law is ``sgn``; the other two are well-posed variants for a v_hat near 0, whose
#: sign no sensor resolves (docs/model.md, "The sign at 0").
SIGNS = (
    Variant("sgn", 0, (), "sgn(v_hat), sgn(0) = 0 (the paper's Simulink sign block)"),
    Variant("deadband", 1, ("sign_eps",), "0 while |v_hat| <= sign_eps, else sgn(v_hat)"),
    Variant("tanh", 2, ("sign_eps",), "tanh(v_hat / sign_eps)"),
)


def _no_coefficients(T_d: float, coeffs: tuple[float, ...]) -> tuple[float, ...]:
    return ()


@dataclass(frozen=True)
class Predictor(Variant):
    """A velocity predictor, with the coefficients c_1..c_n it gives the general structure
    v_hat = v_o + sum_j c_j D^j v_o (D the filter L(s) of eq. 26; fcomp.sim.blocks.predictor)
    as a function of the delay T_d the model assumes and of predictor.coeffs. Their number
    is the predictor's order, the filters of that structure it moves; none for exact and
    none. heun, wired as eqs. (24)-(25) rather than through c, declares one: its order."""

    coefficients: Callable[[float, tuple[float, ...]], tuple[float, ...]] = _no_coefficients


#: Velocity predictors producing v_hat from the delayed measurement v_o (Figure 3). All but
#: exact, none and heun are the general n-th order structure v_hat = v_o + sum c_j D^j v_o
#: with D the filter L(s) of eq. (26) (coefficient N), and differ by their coefficients
#: alone; heun is wired literally as eqs. (24)-(25) (its one declared c_1 only sets its
#: order: the kernel reads T_d itself).
PREDICTORS = (
    Predictor("exact", 0, (), "oracle: v_hat = v (the rows with v(t) exactly known)"),
    Predictor("none", 1, (), "v_hat = v_o (the rows without prediction)"),
    Predictor("euler", 2, ("N",), "eq. (23): c1 = T_d", lambda T_d, c: (T_d,)),
    Predictor("pade1", 3, ("N",), "inverse 1st-order Pade, eq. (28) n = 1: c1 = T_d/2",
              lambda T_d, c: (T_d / 2.0,)),
    Predictor("heun", 4, ("N",), "eqs. (24)-(25): the Euler prediction's derivative "
                                 "through its own L(s)", lambda T_d, c: (T_d,)),
    Predictor("pade2", 5, ("N",), "eq. (31) n = 2 (Maclaurin): c = [T_d, T_d^2/2]",
              lambda T_d, c: (T_d, T_d**2 / 2.0)),
    Predictor("pade2_eq28", 6, ("N",), "eq. (28) n = 2: c = [T_d/2, T_d^2/12]",
              lambda T_d, c: (T_d / 2.0, T_d**2 / 12.0)),
    Predictor("general", 7, ("N", "coeffs"), "user coefficients c_1..c_n (Figure 3)",
              lambda T_d, c: tuple(c)),
)

#: Smith-predictor controller forms: step tracking eqs. (55)-(57), (61)-(63); ramp
#: tracking eqs. (58)-(60), (64)-(66); or no feedback at all, for friction experiments on
#: the mass alone (the reference r(t) is then the applied force u_c in N).
CONTROLLER_FORMS = (
    Variant("step", 0, (), "step tracking, eqs. (55)-(57), (61)-(63)"),
    Variant("ramp", 1, (), "ramp tracking, eqs. (58)-(60), (64)-(66)"),
    Variant("open_loop", 2, (), "no feedback: r(t) is the applied force [N]"),
)

#: Step methods: the paper's ode4 over the whole state; RK4 with the bristle state advanced
#: by its exact exponential solution over the step (velocity held); or RK4 between
#: switching instants that are located and stepped to (sticking as a mode, the bristle
#: state as in rk4_lugre_exp; fcomp.sim.events).
METHODS = (
    Variant("rk4", 0, (), "classical RK4 over the whole state (Simulink's ode4)"),
    Variant("rk4_lugre_exp", 1, (), "RK4, the bristle state by its exact exponential step"),
    Variant("rk4_events", 2, (), "RK4 between located switching instants (fcomp.sim.events)"),
)

#: How the fixed-step methods' delay line returns a delayed value between stored samples.
DELAY_INTERPS = (
    Variant("linear", 0, (), "linear (Simulink's Transport Delay)"),
    Variant("hermite", 1, (), "cubic Hermite with the stored derivatives: keeps RK4's order"),
)


def codes(variants) -> dict[str, int]:
    """name -> code of ``variants`` (Variant or FrictionModel declarations), after checking
    that the codes are distinct."""
    out = {v.name: v.code for v in variants}
    assert len(set(out.values())) == len(variants), f"two of {list(out)} share a code"
    return out


def uses(variants) -> dict[str, tuple[str, ...]]:
    """name -> the parameters each of ``variants`` reads."""
    return {v.name: v.uses for v in variants}


__all__ = ["Variant", "Predictor", "G_FUNCTIONS", "SIGNS", "PREDICTORS", "REFERENCES",
           "CONTROLLER_FORMS", "METHODS", "DELAY_INTERPS", "codes", "uses"]
