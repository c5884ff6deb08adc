"""The event-located method (solver.method = "rk4_events") against answers known exactly:
the mechanics of a mass under set-valued friction, the frictionless loop of plain RK4, the
convergence order of every step method on a run with switching, and one answer per cell."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fcomp import simulate
from fcomp.experiment import config
from fcomp.sim.metrics import result_metrics
from fcomp.model.registry import METHOD

M, FC, FS, FV = 5.0, 4.0, 4.7, 0.4  # Table 1
OPEN_LOOP = {"solver.method": "rk4_events", "controller.form": "open_loop",
             "reference.filter": False, "observer.compensation": False,
             "measurement.delay": 0.0, "solver.step": 1e-3, "solver.log_interval": 1e-3}


def _breakaway_solution(model: str, c: float, t: np.ndarray) -> np.ndarray:
    """v(t) of a mass at rest pushed by u = c t: it sticks until u reaches the static level
    (Fc, or the break-away level Fs for Karnopp's model), then slides against Fc (+ Fv v)."""
    level = FS if model == "stick_slip" else FC
    t0 = level / c
    s = np.clip(t - t0, 0.0, None)
    if model == "coulomb_viscous":  # M v' + Fv v = c s
        return (c / FV) * (s - (M / FV) * (1.0 - np.exp(-FV * s / M)))
    return (c * (t0 * s + s**2 / 2) - FC * s) / M  # M v' = c t - Fc


@pytest.mark.parametrize("model", ["coulomb", "coulomb_viscous", "stick_slip"])
def test_mass_pushed_by_a_force_ramp_breaks_away_at_the_static_level(model):
    c = 3.0
    r = simulate({**OPEN_LOOP, "friction.model": model, "reference.kind": "ramp",
                  "reference.amplitude": c, "solver.horizon": 3.0})
    t0 = (FS if model == "stick_slip" else FC) / c
    before = r.t < t0
    assert np.all(r["v"][before] == 0.0) and np.all(r["x"][before] == 0.0)  # stuck, exactly
    assert np.all(r["F"][before] == r["u"][before])  # the contact holds the applied force
    assert np.max(np.abs(r["v"] - _breakaway_solution(model, c, r.t))) < 1e-12


@pytest.mark.parametrize("model", ["coulomb", "coulomb_viscous", "stick_slip"])
def test_sliding_mass_stops_at_the_instant_friction_takes_its_momentum_and_stays(model):
    v0 = 0.7
    r = simulate({**OPEN_LOOP, "friction.model": model, "reference.amplitude": 0.0,
                  "plant.v0": v0, "solver.horizon": 2.0})
    if model == "coulomb_viscous":  # M v' = -Fc - Fv v
        t_stop = (M / FV) * math.log((v0 + FC / FV) / (FC / FV))
        v = (v0 + FC / FV) * np.exp(-FV * r.t / M) - FC / FV
    else:
        t_stop = M * v0 / FC
        v = v0 - FC / M * r.t
    moving, after = r.t < t_stop, r.t > t_stop
    assert np.max(np.abs(r["v"][moving] - v[moving])) < 1e-12
    assert np.all(r["v"][after] == 0.0)  # no chatter, no creep
    assert np.ptp(r["x"][after]) == 0.0
    assert r.n_events == 1


@pytest.mark.parametrize("delay", [0.1, 0.3])
def test_frictionless_loop_gives_the_log_of_plain_rk4(delay):
    """Without friction and compensation nothing switches inside a step (the breakpoints of
    the delays fall on the grid), so the method is plain RK4 with the delay read by cubic
    Hermite interpolation."""
    base = {"friction.model": "none", "observer.compensation": False, "predictor.name": "heun",
            "measurement.delay": delay, "measurement.interp": "hermite", "solver.horizon": 3.0}
    a = simulate({**base, "solver.method": "rk4"})
    b = simulate({**base, "solver.method": "rk4_events"})
    for name in a.data:
        scale = max(1.0, float(np.max(np.abs(a[name]))))
        assert np.max(np.abs(a[name] - b[name])) < 1e-12 * scale, name


TABLE2 = {"controller.Kp": 4.0, "controller.Kv": 20.0, "reference.filter": False,
          "observer.a_max": 0.94, "predictor.name": "pade1", "observer.k": 5.0,
          "measurement.delay": 0.1, "measurement.interp": "hermite", "solver.horizon": 2.0,
          "solver.log_interval": 8e-3}

#: (method, friction, steps, reference step, order range): the order each method has on a
#: run whose compensation sign and friction switch. Plain RK4 integrates through the
#: switches, and a step that contains one has a local error of O(h): first order.
#: rk4_lugre_exp as well, asymptotically; at coarse steps its exponential bristle update's
#: own error dominates, so over this range its slope lies between 1 and 2. rk4_events
#: steps to every switch and keeps RK4's fourth order.
ORDERS = [
    ("rk4", "coulomb", (2e-4, 1e-4, 5e-5), 2.5e-5, (0.85, 1.15)),
    ("rk4_lugre_exp", "lugre", (2e-4, 1e-4, 5e-5, 2.5e-5), 5e-6, (0.8, 2.2)),
    ("rk4_events", "coulomb", (8e-4, 4e-4, 2e-4, 1e-4), 2.5e-5, (3.7, 4.3)),
    ("rk4_events", "lugre", (2e-3, 1e-3, 5e-4, 2.5e-4), 5e-6, (3.6, 4.6)),
]


def test_every_method_has_an_order_test():
    assert {m for m, *_ in ORDERS} == set(METHOD)


@pytest.mark.parametrize("method, friction, steps, h_ref, bounds", ORDERS,
                         ids=[f"{o[0]}-{o[1]}" for o in ORDERS])
def test_convergence_order_on_a_run_with_switching(method, friction, steps, h_ref, bounds):
    """The slope of log(max |x - x_ref|) against log(h), x_ref from rk4_events at h_ref (in
    the manner of diffrax's test_ode_order)."""
    base = {**TABLE2, "friction.model": friction}
    ref = simulate({**base, "solver.method": "rk4_events", "solver.step": h_ref})
    assert ref.n_events >= 3  # the run does switch
    errs = []
    for h in steps:
        r = simulate({**base, "solver.method": method, "solver.step": h})
        assert r.status == "ok"
        errs.append(np.max(np.abs(r["x"] - ref["x"])))
    slope = np.polyfit(np.log(steps), np.log(errs), 1)[0]
    assert bounds[0] <= slope <= bounds[1], (slope, errs)


def _cell(table: str, case: str, k: float, delay: float, **base):
    exp = config.load(Path(__file__).resolve().parents[1] / "configs" / f"{table}.toml",
                      base=base)
    run = next(r for r in exp.runs if r.labels.get("case") == case
               and r.params.observer.k == k and abs(r.params.measurement.delay - delay) < 1e-9)
    return run


@pytest.mark.parametrize("case, k, delay, base", [
    # by default (no stiction reading) even the step moves this cell: the sign of a
    # creeping v_hat of 1e-12 m/s and less decides it, and rounding decides that sign; with
    # the reading of 1e-9 m/s it converges in the step. Under the conditioning check it has
    # no single value either way (tests/test_conditioning.py, docs/conditioning.md)
    ("pade1", 5.0, 0.2, {"friction.rest_velocity": 1e-9}),
    ("heun", 1.0, 0.2, {}), ("none", 5.0, 0.2, {})])
def test_a_table2_cell_converges_in_the_step(case, k, delay, base):
    """Cells of Table 2 that plain RK4 gives no limit for (settling times moving by seconds
    between h and h/2): with rk4_events the metrics at h and h/2 agree to 0.01 s / 0.001.
    Converging in the step is not having one value: the conditioning check marks all
    three (tests/test_conditioning.py)."""
    run = _cell("table2", case, k, delay, **{"solver.method": "rk4_events", **base})
    out = []
    for h in (1e-3, 5e-4):
        p = run.params.model_copy(update={"solver": run.params.solver.model_copy(
            update={"step": h})})
        r = simulate(p)
        assert r.status == "ok"
        out.append(result_metrics(r, run.metrics))
    for metric, tol in (("rise_time", 0.01), ("settling_time", 0.01), ("steady_state", 1e-3)):
        assert abs(out[0][metric] - out[1][metric]) <= tol, (metric, out)


@pytest.mark.parametrize("predictor", ["exact", "none"])
def test_an_event_run_of_a_sign_code_of_no_sign_diverges(predictor):
    """With the exact predictor, or none, the printed sgn follows the mass's direction mode
    and has no event of its own (fcomp.sim.events.sign_follows_mass). A sign code that no
    module declares has a NaN band and must not be taken for sgn there: its run diverges
    at once, as it does under rk4 (tests/test_blocks.py: its value is NaN)."""
    from fcomp import make_params
    from fcomp.model.registry import STATUS
    from fcomp.sim.simulate import kernel_call

    p = make_params({"solver.method": "rk4_events", "predictor.name": predictor,
                     "solver.step": 1e-4, "solver.horizon": 0.5})
    run, (kp, y0, log) = kernel_call(p)
    out = run(kp._replace(observer_sign=99), y0, log, np.zeros(1, np.int8))
    status, t_fail = out[1], out[2]  # (rows, status, time of divergence, ...)
    assert status == STATUS["diverged"] and t_fail <= 0.01
