"""Every registered friction model under every registered method, against an oracle.

A sliding mass pushed by a constant force in open loop (controller.form = "open_loop",
no compensation, no reference filter) never reverses, so every method must give the same
motion: the analytic one where there is one (no friction, Coulomb, Coulomb with viscous
friction, Karnopp's stick-slip outside its band), else plain RK4 at a step far below the
model's time constants (LuGre's bristles). A model added to the registry without its branch
in one of the methods (the event method's mode_friction, say, would silently apply Coulomb
physics) fails here, and so does a model missing from a derived table.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fcomp.model.friction import MODELS as FRICTION_MODELS
from fcomp.model.method import METHODS
from fcomp.model.params import make_params
from fcomp.model.registry import CHOICES, FRICTION, METHOD
from fcomp.model.relevance import unused
from fcomp.sim.blocks import friction
from fcomp.sim.packing import pack
from fcomp.sim.simulate import simulate


M, FORCE, V0, HORIZON = 5.0, 10.0, 0.5, 1.0
BASE = {"controller.form": "open_loop", "observer.compensation": False,
        "reference.filter": False, "reference.amplitude": FORCE, "plant.v0": V0,
        "solver.horizon": HORIZON, "solver.log_interval": 0.01}
#: The step of each method here [s].
STEP = {"rk4": 1e-4, "rk4_lugre_exp": 1e-4, "rk4_events": 1e-3}


def _analytic(model: str, t: np.ndarray) -> np.ndarray | None:
    """v(t) of M dv/dt = FORCE - F(v) from v(0) = V0 > 0, where F has a closed form."""
    p = make_params({"friction.model": "coulomb"}).friction
    if model == "none":
        return V0 + FORCE / M * t
    if model in ("coulomb", "stick_slip"):  # Karnopp slides at Fc outside its band
        return V0 + (FORCE - p.Fc) / M * t
    if model == "coulomb_viscous":
        v_inf = (FORCE - p.Fc) / p.Fv
        return v_inf + (V0 - v_inf) * np.exp(-p.Fv / M * t)
    return None


def _run(model: str, method: str):
    r = simulate({**BASE, "friction.model": model, "solver.method": method,
                  "solver.step": STEP[method]})
    assert r.status == "ok", (model, method, r.status)
    return r


FRICTION_PARAMETERS = ("Fc", "Fs", "Fv", "v_s", "sigma0", "sigma1", "stick_band")


@pytest.mark.parametrize("model", [m.name for m in FRICTION_MODELS])
def test_the_parameters_relevance_calls_unused_do_not_move_the_run(model):
    """For every registered friction model, a friction parameter that relevance marks
    unused leaves the simulated x, v, u and F unchanged bit for bit when it is 25 % larger,
    and one it marks used moves them: relevance (which the tables and `fcomp params` show)
    says what the compiled laws read. The log's column e is left out: it reads Fc for
    every model (Fc/M - a_hat)."""
    base = {"friction.model": model, "solver.horizon": 2.0, "solver.step": 1e-4,
            "friction.Fs": 1.1, "solver.method": "rk4_lugre_exp"
            if next(m for m in FRICTION_MODELS if m.name == model).bristle else "rk4"}
    ref = simulate(base)
    off = unused(make_params(base))
    for name in FRICTION_PARAMETERS:
        key = f"friction.{name}"
        run = simulate({**base, key: getattr(make_params(base).friction, name) * 1.25})
        same = all(np.array_equal(ref[c], run[c]) for c in ("x", "v", "u", "F"))
        assert same == (key in off), (model, key, "unused" if key in off else "used")
    assert set(CHOICES["friction.model"]) == {m.name for m in FRICTION_MODELS}


def test_the_compiled_friction_tables_follow_the_declarations():
    """can_stick, static_level and has_bristle, compiled, answer for every model as its
    declaration in fcomp.model.friction says."""
    for m in FRICTION_MODELS:
        kp = pack(make_params({"friction.model": m.name, "friction.Fs": 4.5}))
        assert friction.can_stick(m.code) == (m.static is not None), m.name
        assert friction.has_bristle(m.code) == m.bristle, m.name
        assert friction.static_level(kp, 3.0) == {"Fc": 3.0, "Fs": 4.5, None: 0.0}[m.static]


def test_a_code_without_its_branch_gives_no_force_but_nan():
    """A model declared without its branch in the compiled laws does not fall through to
    another model's physics (Coulomb's, say): its force is NaN, so its runs diverge."""
    kp = pack(make_params({"friction.model": "coulomb"}))._replace(friction_model=63)
    F, _ = friction.friction_force(kp, 0.0, 0.1, 1.0, 0.0)
    assert math.isnan(F)
    for d in (-1.0, 0.0, 1.0):
        F, _ = friction.mode_friction(kp, 4.0, d, 0.1 * d, 1.0, 0.0)
        assert math.isnan(F), d



@pytest.mark.parametrize("method", sorted(METHOD))
@pytest.mark.parametrize("model", sorted(FRICTION))
def test_a_pushed_sliding_mass_moves_alike_under_every_method(model, method):
    exact = _analytic(model, np.linspace(0.0, HORIZON, round(HORIZON / 0.01) + 1))
    if exact is None:  # LuGre: no closed form, convergence to a fine RK4 solution instead
        return _converges(model, method)
    r = _run(model, method)
    assert np.all(r.data["v"] > 0)  # it never stops: no stick logic is involved
    err = float(np.max(np.abs(r.data["v"] - exact)))
    assert err <= 1e-9 * float(np.max(np.abs(exact))), (model, method, err)


def _converges(model: str, method: str) -> None:
    """The bristle state's transient (a time constant of about 0.1 ms here) has no closed
    form: against plain RK4 at 1e-6 s, the method's error falls at least like h^2.5 from
    h to h/2 (RK4, with the exponential bristle step on each stage; measured 3.1-3.9) and
    is below 1e-4 m/s at h/2, unless it is at round-off already at h (Dahl's model under
    plain RK4: 4e-11 m/s at h = 2e-5 s, the reference's own rounding)."""
    ref = simulate({**BASE, "friction.model": model, "solver.method": "rk4",
                    "solver.step": 1e-6}).data["v"]
    h = {"rk4": 2e-5, "rk4_lugre_exp": 1e-4, "rk4_events": 5e-4}[method]
    errs = []
    for step in (h, h / 2):
        r = simulate({**BASE, "friction.model": model, "solver.method": method,
                      "solver.step": step})
        assert r.status == "ok" and np.all(r.data["v"] > 0)
        errs.append(float(np.max(np.abs(r.data["v"] - ref))))
    converged = errs[0] <= 1e-9 * float(np.max(np.abs(ref)))
    assert errs[1] <= 1e-4 and (converged or errs[0] / errs[1] >= 2 ** 2.5), (model, method,
                                                                            errs)


# --------------------------------------------------------------------------------------
# The step methods' declarations (fcomp.model.method) against what their kernels do
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("decl", METHODS, ids=lambda m: m.name)
def test_a_method_locates_events_and_reads_the_interpolation_as_declared(decl):
    """A method that declares ``locates_events`` reports the switching instants it located
    (SimResult.n_events) and runs the same with either ``measurement.interp`` (its delay
    history has its own rule between breakpoints), which the relevance rule then calls
    unused; the others report none, and their delayed runs move with the interpolation
    (the RK4 stages read the delay line between its samples)."""
    base = {"friction.model": "coulomb", "measurement.delay": 0.05, "solver.horizon": 1.0,
            "solver.method": decl.name, "solver.step": 1e-3 if decl.locates_events else 1e-4}
    runs = {interp: simulate({**base, "measurement.interp": interp})
            for interp in ("linear", "hermite")}
    assert all(r.status == "ok" for r in runs.values())
    assert (runs["linear"].n_events is not None) == decl.locates_events
    same = np.array_equal(runs["linear"].data["x"], runs["hermite"].data["x"])
    assert same == decl.locates_events
    # the relevance rule reads the declaration: this checks the rule, the runs above the
    # declaration
    assert ("measurement.interp" in unused(make_params(base))) == decl.locates_events


#: Whether each method advances the bristle state by its exponential solution, as its
#: module's docstring describes it: written here, since the rk4 kernel takes its own choice
#: from the declaration, which a test of the declaration cannot then read.
STEPS_BRISTLES_EXACTLY = {"rk4": False, "rk4_lugre_exp": True, "rk4_events": True}


@pytest.mark.parametrize("decl", METHODS, ids=lambda m: m.name)
def test_a_method_that_steps_the_bristles_exactly_takes_a_step_plain_rk4_cannot(decl):
    """LuGre's bristle state (eq. 68) is stiff: sliding at v its rate is
    lambda = sigma0 |v| / h(v) (eq. 70's h), and at a step of 1e-3 s h lambda lies far
    beyond RK4's stability interval (|h lambda| <= 2.79) over a fifth of the run or more
    (checked here on the exponential step's own log). Plain RK4 then blows up; a method
    that declares ``exact_bristle`` advances z by its exponential solution
    (fcomp.sim.blocks.friction.bristle_exact) and does not. (At 5e-4 s the run leaves
    the interval too, but plain RK4 stays bounded there, only inaccurate.)"""
    step = 1e-3
    run = {"friction.model": "lugre", "solver.step": step, "solver.horizon": 5.0}
    f = make_params(run).friction
    exact = simulate({**run, "solver.method": "rk4_lugre_exp"})
    assert exact.status == "ok"
    v = exact.data["v"]
    rate = f.sigma0 * np.abs(v) / (f.Fc + (f.Fs - f.Fc) * np.exp(-(v / f.v_s) ** 2))
    assert np.mean(step * rate > 2.79) > 0.2
    r = simulate({**run, "solver.method": decl.name})
    assert decl.exact_bristle == STEPS_BRISTLES_EXACTLY[decl.name]
    assert (r.status == "ok") == decl.exact_bristle, r.status
