"""What a velocity predictor declares.

A predictor is one module of this package that defines ``P``, a :class:`Predictor`. All
but exact, none and heun are the general n-th order structure of Figure 3,
v_hat = v_o + sum_j c_j D^j v_o with D the filter L(s) = sN/(s + N) of eq. (26), which the
kernels integrate for any coefficients (fcomp.sim.blocks.predictor): such a predictor is
its coefficients alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


def no_coefficients(T_d: float, coeffs: tuple[float, ...]) -> tuple[float, ...]:
    """No filter of the general structure moves (exact, none)."""
    return ()


@dataclass(frozen=True)
class Predictor:
    """A velocity predictor producing v_hat from the delayed measurement v_o (Figure 3),
    declared once, in its own module, with the coefficients c_1..c_n it gives the general
    structure as a function of the delay T_d the model assumes and of predictor.coeffs.
    Their number is the predictor's order, the filters of that structure it moves; none
    for exact and none. heun, wired as eqs. (24)-(25) rather than through c, declares one:
    its order."""

    name: str  # the config's predictor.name, and the module's name
    code: int  # the kernel's integer code; never reused, never renumbered
    uses: tuple[str, ...]  # predictor.* parameters it reads
    law: str  # what it computes, with the paper's equation
    coefficients: Callable[[float, tuple[float, ...]], tuple[float, ...]] = no_coefficients
