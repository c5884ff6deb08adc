"""Name registries: the strings a config uses, mapped to the integer codes the kernel reads.

This module is the only source of the model choices of the paper (friction model, observer
function g, velocity predictor, reference signal, controller form, step method, delay
interpolation): fcomp.model.params builds its ``Literal`` types from these keys and the blocks take
their codes from these values (tests/test_registry.py checks both). The kernel never sees a
string; it branches on the codes. Adding a variant means adding a key here, a branch in the
block that implements it, and its parameters, if it has new ones, in fcomp.model.params; a
friction model is declared in fcomp.model.friction_models instead (docs/model.md, "Adding
a friction model").
"""

from __future__ import annotations

from fcomp.model.friction_models import MODELS as FRICTION_MODELS

#: Friction models acting on the mass (eq. 2 and eqs. 68-70), declared in
#: fcomp.model.friction_models with what they use and how they stick.
FRICTION = {m.name: m.code for m in FRICTION_MODELS}

#: Observer functions g(v) of eqs. (3)-(4) / (32)-(33); each has g' in sector [0, inf].
G_FUNCTION = {
    "lncosh": 0,  # k*ln(cosh(alpha*v)), Table 1
    "power": 1,  # k*|v|^mu, Friedland and Park (1992)
    "quadratic": 2,  # k*v^2/2
    "abs": 3,  # k*|v|, Lemma 1 gives e(t) = e(0)*exp(-k*t)
}

#: The sign of v_hat in the compensation u_c + M a_hat sgn(v_hat) and in eq. (32). The
#: printed law is ``sgn``; the other two are well-posed variants for a v_hat near 0, whose
#: sign no sensor resolves (docs/model.md, "The sign at 0").
SIGN = {
    "sgn": 0,  # sgn(v_hat), sgn(0) = 0 (the paper's Simulink sign block)
    "deadband": 1,  # 0 while |v_hat| <= observer.sign_eps, else sgn(v_hat)
    "tanh": 2,  # tanh(v_hat / observer.sign_eps)
}

#: Velocity predictors producing v_hat from the delayed measurement v_o (Figure 3).
#: All but exact, none and heun are the general n-th order structure
#: v_hat = v_o + sum c_j L^j v_o; ``heun`` is wired literally as eqs. (24)-(25).
PREDICTOR = {
    "exact": 0,  # oracle: v_hat = v (the "exactly known v(t)" rows)
    "none": 1,  # v_hat = v_o (the "without prediction" rows)
    "euler": 2,  # eq. (23): c1 = T_d
    "pade1": 3,  # inverse 1st-order Pade, eq. (28) n=1: c1 = T_d/2
    "heun": 4,  # eqs. (24)-(25), derivative of the Euler prediction through its own L(s)
    "pade2": 5,  # eq. (31) n=2 (Maclaurin): c = [T_d, T_d^2/2]
    "pade2_eq28": 6,  # eq. (28) n=2 coefficients: c = [T_d/2, T_d^2/12]
    "general": 7,  # user coefficients c_1..c_n (Figure 3)
}

#: Reference signals r(t) entering the reference filter H_p(s), eq. (67).
REFERENCE = {
    "step": 0,
    "square": 1,
    "triangle": 2,
    "sine": 3,
    "ramp": 4,
}

#: Smith-predictor controller forms: step tracking eqs. (55)-(57), (61)-(63);
#: ramp tracking eqs. (58)-(60), (64)-(66); or no feedback at all, for friction experiments
#: on the mass alone (the reference r(t) is then the applied force u_c in N).
CONTROLLER = {
    "step": 0,
    "ramp": 1,
    "open_loop": 2,
}

#: Step methods: the paper's ode4 over the whole state; RK4 with the LuGre bristle state
#: advanced by its exact exponential solution over the step (velocity held); or RK4
#: between switching instants that are located and stepped to (sticking as a mode, the
#: bristle state as in rk4_lugre_exp).
METHOD = {
    "rk4": 0,
    "rk4_lugre_exp": 1,
    "rk4_events": 2,  # RK4 between located switching instants (fcomp.sim.events)
}

#: How the ring buffers return a delayed value between stored samples.
DELAY_INTERP = {
    "linear": 0,  # Simulink's Transport Delay
    "hermite": 1,  # cubic Hermite with the stored derivatives: keeps RK4's 4th order
}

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
