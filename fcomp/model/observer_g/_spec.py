"""What an observer function g declares.

An observer function is one module of this package that defines ``G``, a
:class:`GFunction`. Its laws are plain Python functions of floats, so that this package
imports neither numba nor the simulation; fcomp.sim.blocks.observer compiles them into
the kernels. A law may call only ``abs``, ``min``, ``max`` and ``math``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class GFunction:
    """One function g(v) of the observer, eqs. (32)-(33), declared once, in its own module.
    Its slope g' must lie in the sector [0, inf] (Remark 1): g'(v) sgn(v) >= 0, and g(0) = 0
    so that z(0) = a_hat(0) + g(v(0)) starts the estimate where asked.

    Both laws take (v [m/s], k, alpha, mu), the observer's gain and the two shape
    parameters (observer.k, observer.alpha, observer.mu), whether they read them or not:

    - ``value(v, k, alpha, mu) -> g(v)`` [m/s^2], eq. (33);
    - ``slope(v, k, alpha, mu) -> g'(v)`` [1/s], eq. (32).
    """

    name: str  # the config's observer.g, and the module's name
    code: int  # the kernel's integer code; never reused, never renumbered
    uses: tuple[str, ...]  # observer.* parameters it reads besides the gain k
    law: str  # what it computes, with its source
    value: Callable
    slope: Callable
