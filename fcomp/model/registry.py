"""Name registries: the strings a config uses, mapped to the integer codes the kernel reads.

The model choices of the paper (friction model, observer function g, sign of the
compensation, velocity predictor, reference signal, step method, controller form, delay
interpolation) are declared in fcomp.model.friction, fcomp.model.observer_g,
fcomp.model.sign, fcomp.model.reference, fcomp.model.predictor, fcomp.model.method and
fcomp.model.variants; here they are the name -> code tables that fcomp.model.params builds
its ``Literal`` types from and the blocks take their codes from (tests/test_registry.py
checks both). The kernel never sees a string; it branches on
the codes. Adding a friction model, an observer function g, a sign, a reference signal, a
predictor of the general structure or a step method an existing kernel runs is adding its
module to its package (and for the method its branch in that kernel; docs/model.md,
"Adding a friction model", "Adding another model choice"); adding another variant means
declaring it in fcomp.model.variants, a branch in the block that implements it, and its
parameters, if it has new ones, in fcomp.model.params.
"""

from __future__ import annotations

from fcomp.model import variants
from fcomp.model.friction import MODELS as FRICTION_MODELS
from fcomp.model.variants import codes

#: Friction models acting on the mass (eq. 2 and eqs. 68-70), declared in
#: fcomp.model.friction with what they use and how they stick.
FRICTION = codes(FRICTION_MODELS)

#: The other model choices, declared with what they read in fcomp.model.variants (which
#: takes the functions g, the signs, the references, the predictors and the methods from
#: their packages).
G_FUNCTION = codes(variants.G_FUNCTIONS)
SIGN = codes(variants.SIGNS)
PREDICTOR = codes(variants.PREDICTORS)
REFERENCE = codes(variants.REFERENCES)
CONTROLLER = codes(variants.CONTROLLER_FORMS)
METHOD = codes(variants.METHODS)
DELAY_INTERP = codes(variants.DELAY_INTERPS)

#: Every registry, by the dotted parameter whose value names one of its keys.
CHOICES = {
    "friction.model": FRICTION,
    "observer.g": G_FUNCTION,
    "observer.sign": SIGN,
    "predictor.name": PREDICTOR,
    "reference.kind": REFERENCE,
    "controller.form": CONTROLLER,
    "solver.method": METHOD,
    "measurement.interp": DELAY_INTERP,
}

#: Maximum order of the general predictor (number of cascaded L(s) filters).
MAX_PREDICTOR_ORDER = 4

#: How a run ended, as the kernel returns it.
#: chattering: rk4_events stopped a run whose switching instants accumulate (more than
#: fcomp.sim.events.MAX_EVENTS_PER_STEP in one step); interrupted: the caller asked the kernel
#: to stop (fcomp.sim.simulate raises KeyboardInterrupt).
STATUS = {"ok": 0, "diverged": 1, "chattering": 2, "interrupted": 3}
STATUS_NAMES = {code: name for name, code in STATUS.items()}

#: The step-response metrics of a run (fcomp.sim.metrics computes them), by column name.
METRIC_NAMES = (
    "rise_time",
    "settling_time",
    "steady_state",
    "overshoot",
    "peak",
    "peak_time",
    "iae",
    "final_abs_e",
)

#: How a sweep runs its simulations (fcomp.sweep.runner): ``auto`` picks ``sequential`` (in one
#: process, no worker start-up) or ``loky`` from the sweep's expected cost.
BACKENDS = ("auto", "loky", "threading", "sequential", "dask")

#: The formats of ``fcomp report`` (fcomp.report.tables).
REPORT_FORMATS = ("text", "markdown", "csv", "latex")

#: The styles of figures, ``--style`` (fcomp.report.figstyle), the default first.
FIGURE_STYLES = ("screen", "paper")
