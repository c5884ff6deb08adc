"""The kernel's boundary: what it reads, what it integrates, what it logs, in one place each.

- :data:`FIELDS` is the only definition of the kernel's parameters. Each field is named
  after the SimParams field it comes from (``friction.sigma0`` -> ``friction_sigma0``), or,
  for the few quantities derived from several fields, after what it is (``delay_steps``).
  :data:`KernelParams`, the named tuple of scalars the compiled kernel takes, is generated
  from it, and :func:`pack` fills it. Model choices arrive as the integer codes of
  fcomp.model.registry.
- :data:`STATE` names the components of the state vector y, :data:`LOG_COLUMNS` the
  columns of the log; the index constants the kernel uses are generated from them.
"""

from __future__ import annotations

import functools
import math
from collections import namedtuple
from dataclasses import dataclass
from operator import attrgetter
from typing import Any, Callable

import numpy as np

from fcomp.model.friction import is_outside, kernel_code, outside, source_digest
from fcomp.sim.blocks.friction import (OUTSIDE_SIG, WHAT_DZ, WHAT_F, WHAT_SLIDE,
                                       compile_module)
from fcomp.sim.blocks.observer import g_value
from fcomp.sim.blocks.predictor import predictor_coefficients, predictor_order
from fcomp.sim.jit import c_callback, callback_address, compiled_law, loader
from fcomp.model.params import Friction, SimParams, steps
from fcomp.model.registry import CHOICES

#: Components of the state vector y, in order (eqs. (1)-(2), (32), (67), (68) and the
#: internal models of the Smith controllers, eqs. (56), (62)).
STATE = (
    "x",  # plant position [m], eq. (1)
    "v",  # plant velocity [m/s], eq. (2)
    "z_d",  # LuGre bristle deflection [m], eq. (68)
    "v_m",  # velocity-loop model velocity, integral of u_0 (eq. 56)
    "i_v",  # velocity-loop PI integral (ramp form, eq. 59)
    "x_m1",  # position-loop model: integral of v_ref (eq. 62)
    "v_mp",  # position-loop model of the delay-free velocity loop T_0v (eq. 57)
    "i_mp",  # ... and its PI integral (ramp form, eq. 60)
    "x_m2",  # position-loop model: T_0v v_ref / s (eq. 62)
    "i_p",  # position-loop PI integral (ramp form, eq. 65)
    "r_f",  # filtered reference, eq. (67)
    "z",  # observer state, eq. (32)
    "w1", "w2", "w3", "w4",  # the cascaded L(s) filters of the predictor, eq. (26)
    "w_heun",  # heun: L(s) on the Euler prediction, eq. (24)
)
NSTATE = len(STATE)
(X, V, ZB, VMV, IV, XM1, VMP, IMP, XM2, IP, RF, ZO, W0, W1, W2, W3, WH) = range(NSTATE)

#: Columns of the log, one row every ``log_every`` steps.
LOG_COLUMNS = ("t", "r", "r_f", "x", "x_o", "v", "v_o", "v_hat", "u", "F", "a_hat", "e", "e_v")
NLOG = len(LOG_COLUMNS)
#: What each log column is, and its unit (help(simulate), the units of stored series).
LOG_MEANING = {
    "t": ("time", "s"),
    "r": ("reference r(t)", "m"),
    "r_f": ("filtered reference, H_p(s) r", "m"),
    "x": ("position", "m"),
    "x_o": ("measured position x(t - T_d)", "m"),
    "v": ("velocity", "m/s"),
    "v_o": ("measured velocity v(t - T_d)", "m/s"),
    "v_hat": ("predicted velocity", "m/s"),
    "u": ("force applied to the mass, compensation included", "N"),
    "F": ("friction force", "N"),
    "a_hat": ("friction estimate", "m/s^2"),
    "e": ("friction-estimation error Fc/M - a_hat", "m/s^2"),
    "e_v": ("velocity-prediction error v - v_hat", "m/s"),
}

#: Signals kept in the delay line: the plant's x and v (measured through the true delay)
#: and the Smith models' v_m and x_m2 (delayed by the assumed delay).
DELAYED = ("x", "v", "v_m", "x_m2")
NDELAYED = len(DELAYED)

#: Extra slots of the delay line's ring beyond ceil(delay / step). A stage at t_i + h reads
#: the sample floor(i + 1 - d) and the one after it while sample i is the newest written,
#: so ceil(d) + 2 slots are needed; one more keeps a slot of margin for rounding in d.
RING_SLACK = 3


@dataclass(frozen=True)
class Field:
    """One scalar the kernel reads: its name, its type and how it comes from SimParams."""

    name: str
    kind: type
    get: Callable[[SimParams], Any]


def _param(dotted: str, kind: type = float) -> Field:
    """A SimParams field passed as it is, named after its dotted path."""
    return Field(dotted.replace(".", "_"), kind, attrgetter(dotted))


def _choice(dotted: str) -> Field:
    """A model choice, passed as its registry code."""
    registry = CHOICES[dotted]
    get = attrgetter(dotted)
    return Field(dotted.replace(".", "_"), int, lambda p: registry[get(p)])


def _callback(address):
    """The address of a C callback, an int (in Python, with the JIT off, the function), or
    None: the kind of the field friction_outside_law."""
    return address


def _outside_law(p: SimParams):
    """The address of the callback of a model from outside the package; None for a
    built-in, for whose runs the kernels are compiled without an indirect call
    (fcomp.sim.jit.call_law). The kernels are thus compiled once for the built-in models
    and, on the first run of a model from outside, once for all such models."""
    if not is_outside(p.friction.model):
        return None
    return callback_address(outside_law(p.friction.model))


@functools.lru_cache(maxsize=1)
def _params_loader():
    """load(address) -> KernelParams in compiled code (fcomp.sim.jit.loader), of the numba
    type of the parameter tuple of a run of a model from outside the package: a default
    run's, with the callback's address an int64."""
    import numba
    from numba import types

    built_in = numba.typeof(pack(SimParams()))
    members = list(built_in.types)
    members[KernelParams._fields.index("friction_outside_law")] = types.int64
    return loader(types.NamedTuple(members, KernelParams))


def _no_slide(p, Fc, d, v, u, z):
    """The slide of a model that has none (it cannot stick): never called."""
    return math.nan, 0.0


def _no_level(p, v, Fc):
    """The level of a model without a bristle state: never called."""
    return math.nan


compiled_law(_no_slide)
compiled_law(_no_level)


@functools.lru_cache(maxsize=None)
def outside_law(name: str):
    """The laws of the friction model of the module ``name`` (outside the package) as one C
    callback of fcomp.sim.blocks.friction.OUTSIDE_SIG, which reads the kernel's parameter
    tuple at the address it is given and returns what it is asked for (WHAT_*). It is
    compiled once and cached on disk under the text of the module (a change to it compiles
    it again; the kernels themselves never compile for any such model)."""
    model = outside(name)
    compile_module(name)
    load = _params_loader()
    force = model.force
    slide = _no_slide if model.slide is None else model.slide
    level = _no_level if model.level is None else model.level

    def law(what, Fc, d, v, u, z, at):
        p = load(at)
        if what == WHAT_F:
            return force(p, Fc, v, u, z)[0]
        if what == WHAT_DZ:
            return force(p, Fc, v, u, z)[1]
        if what == WHAT_SLIDE:
            return slide(p, Fc, d, v, u, z)[0]
        return level(p, v, Fc)

    return c_callback(law, OUTSIDE_SIG, source_digest(name))


def _coefficients(p: SimParams) -> np.ndarray:
    return predictor_coefficients(p.predictor.name, p.assumed_delay, p.predictor.coeffs)


def _ring_size(p: SimParams) -> int:
    h = p.solver.step
    return int(math.ceil(max(steps(p.measurement.delay, h), steps(p.assumed_delay, h)))) \
        + RING_SLACK


#: The kernel's parameters. Model choices are registry codes; ``observer_a_max`` is inf
#: when observer.a_max is unset; ``projection`` (a_hat itself kept in [0, a_max]) and
#: ``comp_clip`` (only the compensation's a_hat clipped) say what the bound acts on.
FIELDS: tuple[Field, ...] = (
    _param("plant.M"),
    Field("friction_model", int, lambda p: kernel_code(p.friction.model)),
    # the friction block's parameters, those the models declare included (fcomp.model.friction)
    *(_param(f"friction.{name}") for name in Friction.model_fields if name != "model"),
    # the laws of a model from outside the package: a C callback's address (None: built-in)
    Field("friction_outside_law", _callback, _outside_law),
    _choice("controller.form"),
    _param("controller.Kp"),
    _param("controller.Kv"),
    _choice("reference.kind"),
    _param("reference.amplitude"),
    _param("reference.start"),
    _param("reference.period"),
    _param("reference.frequency"),
    _param("reference.filter", bool),
    _param("reference.w_pc"),
    _choice("observer.g"),
    _param("observer.k"),
    _param("observer.alpha"),
    _param("observer.mu"),
    _param("observer.compensation", bool),
    Field("observer_a_max", float,
          lambda p: math.inf if p.observer.a_max is None else p.observer.a_max),
    _param("observer.gamma"),
    _choice("observer.sign"),
    _param("observer.sign_eps"),
    Field("projection", bool,
          lambda p: p.observer.a_max is not None and p.observer.bound_on == "estimate"),
    Field("comp_clip", bool,
          lambda p: p.observer.a_max is not None and p.observer.bound_on == "compensation"),
    _choice("predictor.name"),
    _param("predictor.N"),
    Field("predictor_c1", float, lambda p: _coefficients(p)[0]),
    Field("predictor_c2", float, lambda p: _coefficients(p)[1]),
    Field("predictor_c3", float, lambda p: _coefficients(p)[2]),
    Field("predictor_c4", float, lambda p: _coefficients(p)[3]),
    Field("predictor_order", int, lambda p: predictor_order(p.predictor.name, p.predictor.coeffs)),
    _param("measurement.delay"),
    _choice("measurement.interp"),
    _param("measurement.noise_x"),
    _param("measurement.noise_v"),
    _param("measurement.bias_v"),
    _param("measurement.quant_x"),
    _param("measurement.quant_v"),
    _param("measurement.seed", int),
    _choice("solver.method"),
    _param("solver.step"),
    _param("solver.bound"),
    # derived: the delays in steps of h (fractional in general), the delay the Smith models
    # and the predictor assume, the grid
    Field("delay_steps", float, lambda p: steps(p.measurement.delay, p.solver.step)),
    Field("assumed_delay", float, lambda p: p.assumed_delay),
    Field("assumed_delay_steps", float, lambda p: steps(p.assumed_delay, p.solver.step)),
    Field("n_steps", int, lambda p: int(round(p.solver.horizon / p.solver.step))),
    Field("log_every", int, lambda p: int(round(p.solver.log_interval / p.solver.step))),
    Field("ring_size", int, _ring_size),
)

KernelParams = namedtuple("KernelParams", [f.name for f in FIELDS])
KernelParams.__doc__ = "The scalars the compiled kernel reads (fcomp.sim.packing.FIELDS)."

assert len(set(KernelParams._fields)) == len(FIELDS), "two fields share a name"


def pack(p: SimParams) -> KernelParams:
    """The kernel's parameters of a run, each converted to its field's type."""
    return KernelParams(*(f.kind(f.get(p)) for f in FIELDS))


def initial_state(p: SimParams) -> np.ndarray:
    """y(0): the plant at (x0, v0), every other state at rest (reconstruction.md item 7),
    the derivative filters at rest on v_o(0) = v0, and z(0) = a_hat0 + g(v_hat(0)) so that
    a_hat(0) = a_hat0."""
    y0 = np.zeros(NSTATE)
    y0[X], y0[V] = p.plant.x0, p.plant.v0
    y0[W0] = y0[WH] = p.plant.v0
    ob = p.observer
    y0[ZO] = ob.a_hat0 + g_value(CHOICES["observer.g"][ob.g], p.plant.v0, ob.k, ob.alpha, ob.mu)
    return y0


def log_rows(kp: KernelParams) -> int:
    """Rows of the log of a run that reaches its horizon."""
    return kp.n_steps // kp.log_every + 1
