"""The simulation core against answers known independently of it (issue 2, tests 1-7)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, signal

from fcomp import ParameterError, make_params, simulate
from fcomp.model.friction import lugre

NO_FRICTION = {"friction.model": "none", "observer.compensation": False}


def _eq63_with_filter(t, Kp=5.0, Kv=15.0, w_pc=3.0):
    """Delay-free part of eq. (63) times H_p(s) of eq. (67), by scipy.signal."""
    num = [Kp * Kv * w_pc]
    den = np.polymul(np.polymul([1, Kp], [1, Kv]), [1, w_pc])
    return signal.step(signal.lti(num, den), T=t)[1]


@pytest.mark.parametrize("delay", [0.0, 0.1, 0.3])
def test_no_friction_matches_eq63(delay):
    r = simulate({**NO_FRICTION, "measurement.delay": delay, "solver.horizon": 5.0})
    expected = _eq63_with_filter(r.t)
    assert np.max(np.abs(r["x"] - expected)) < 1e-6
    n = int(round(delay / 1e-3))  # log interval 1 ms: x_o is x shifted by exactly T_d
    assert np.max(np.abs(r["x_o"][n:] - r["x"][: len(r.t) - n])) < 1e-12
    assert np.all(r["x_o"][:n] == 0.0)


def test_smith_predictor_makes_x_independent_of_delay():
    xs = [simulate({**NO_FRICTION, "measurement.delay": d, "solver.horizon": 4.0})["x"]
          for d in (0.0, 0.1, 0.2, 0.3)]
    for x in xs[1:]:
        assert np.max(np.abs(x - xs[0])) < 1e-12


def test_ramp_form_tracks_a_ramp_and_step_form_lags_by_known_amount():
    base = {**NO_FRICTION, "reference.kind": "ramp", "reference.amplitude": 0.5,
            "reference.filter": False, "solver.horizon": 6.0, "measurement.delay": 0.1}
    ramp = simulate({**base, "controller.form": "ramp"})
    assert abs(ramp["r"][-1] - ramp["x"][-1]) < 1e-6
    # type-1 loop Kp Kv/((s+Kp)(s+Kv)) lags a ramp of slope a by a*(1/Kp + 1/Kv)
    step = simulate({**base, "controller.form": "step"})
    assert step["r"][-1] - step["x"][-1] == pytest.approx(0.5 * (1 / 5 + 1 / 15), rel=1e-6)


def test_rk4_is_fourth_order_on_the_closed_loop():
    base = {**NO_FRICTION, "reference.kind": "sine", "reference.frequency": 0.5,
            "measurement.delay": 0.1, "measurement.interp": "hermite",
            "predictor.name": "pade2", "solver.horizon": 2.0, "solver.log_interval": 0.004}
    runs = [simulate({**base, "solver.step": h}) for h in (4e-3, 2e-3, 1e-3, 5e-4)]
    for name in ("x", "a_hat"):
        d = [np.max(np.abs(a[name] - b[name])) for a, b in zip(runs, runs[1:])]
        orders = np.log2([d[0] / d[1], d[1] / d[2]])  # error ratio 16 when h halves
        assert np.all(np.abs(orders - 4.0) < 0.3), (name, orders)


def _with_integral_of_G(r, G):
    return integrate.cumulative_trapezoid(G, r.t, initial=0.0)


def test_lemma1_abs_g_gives_exp_decay():
    """Lemma 1 with g = k|v|: G = k while v > 0, so e(t) = e(0) exp(-k t)."""
    k = 2.0
    r = simulate({"friction.model": "coulomb", "predictor.name": "exact", "observer.g": "abs",
                  "observer.k": k, "plant.v0": 1.0, "reference.kind": "ramp",
                  "reference.filter": False, "controller.form": "ramp",
                  "solver.horizon": 4.0})
    assert np.all(r["v"][1:] > 0.2)  # the lemma's condition |v| >= alpha > 0
    e0 = 4.0 / 5.0
    assert np.max(np.abs(r["e"] - e0 * np.exp(-k * r.t))) < 1e-9


def test_remark3_sinusoid_decay_matches_exp_integral_of_G():
    """Eq. (13) with g = k v^2/2, G = k|v|, on a closed loop tracking a sine."""
    k = 3.0
    r = simulate({"friction.model": "coulomb", "predictor.name": "exact",
                  "observer.g": "quadratic", "observer.k": k, "reference.kind": "sine",
                  "reference.frequency": 0.5, "reference.amplitude": 0.5,
                  "controller.form": "ramp", "solver.horizon": 3.0,
                  "solver.log_interval": 1e-4})
    G = k * np.abs(r["v"])
    expected = r["e"][0] * np.exp(-_with_integral_of_G(r, G))
    assert r["e"][-1] < 0.5 * r["e"][0]  # it did decay
    assert np.max(np.abs(r["e"] - expected)) < 1e-5


def test_coulomb_exact_velocity_k5_converges_to_friction_free():
    base = {"predictor.name": "exact", "observer.k": 5.0, "solver.horizon": 20.0}
    r = simulate({**base, "friction.model": "coulomb"})
    free = simulate({**base, **NO_FRICTION})
    # e decays while the mass moves (Lemma 2); once it rests at the set point G = 0 and e
    # freezes, so the step response leaves a small residual instead of exactly zero.
    e = r["e"]
    assert abs(e[0]) == pytest.approx(0.8)
    assert abs(e[-1]) < 0.03 and np.all(np.abs(e) <= abs(e[0]) + 1e-12)
    assert np.max(np.abs(r["x"] - free["x"])) < 0.05
    assert abs(r["x"][-1] - free["x"][-1]) < 5e-3


def test_lugre_at_constant_velocity_gives_eq71():
    """Block: integrate eq. (68) at fixed v to steady state; force equals eq. (71)."""
    par = dict(Fc=4.0, Fs=4.7, v_s=1e-3, sigma0=1e5)
    for v in (-0.02, -1e-3, 5e-4, 2e-3, 0.3):
        sol = integrate.solve_ivp(lambda t, z: [lugre.zdot(v, z[0], **par)],
                                  (0, 5.0), [0.0], method="LSODA", rtol=1e-10, atol=1e-14)
        z = sol.y[0, -1]
        zdot = lugre.zdot(v, z, **par)
        F = 1e5 * z + np.sqrt(1e5) * zdot + 0.4 * v  # eq. (69)
        assert F == pytest.approx(lugre.steady_force(v, 4.0, 4.7, 1e-3, 0.4), rel=1e-6)


def test_lugre_closed_loop_force_on_a_ramp_is_eq71():
    slope = 0.2
    r = simulate({"friction.model": "lugre", "observer.compensation": False,
                  "reference.kind": "ramp", "reference.amplitude": slope,
                  "reference.filter": False, "controller.form": "ramp",
                  "solver.step": 1e-5, "solver.horizon": 4.0})
    assert r["v"][-1] == pytest.approx(slope, rel=1e-4)
    assert r["F"][-1] == pytest.approx(lugre.steady_force(slope, 4.0, 4.7, 1e-3, 0.4), rel=1e-4)


@pytest.mark.parametrize(
    "overrides, names",
    [
        ({"plant.M": -1.0}, "plant.M"),
        ({"measurement.delay": -0.1}, "measurement.delay"),
        ({"predictor.N": 0.0}, "predictor.N"),
        ({"friction.model": "stribeck"}, "coulomb"),
        ({"predictor.name": "rk45"}, "pade1"),
        ({"observer.g": "tanh"}, "lncosh"),
        ({"solver.step": 3e-4, "solver.horizon": 1.0}, "solver.step"),
        ({"measurement.delay": 5e-5}, "measurement.delay"),
        ({"observer.kk": 1.0}, "observer.kk"),
    ],
)
def test_bad_parameters_raise_one_type_naming_the_parameter(overrides, names):
    with pytest.raises(ParameterError, match=names.replace(".", r"\.")):
        simulate(overrides)


def test_projection_keeps_a_hat_in_its_interval_and_recovers():
    """observer.a_max: z is moved so that a_hat = z - g(v_hat) stays in [0, a_max]; unlike a
    plain clip the estimate does not wind up below 0 and can rise again (anti-windup)."""
    base = {"friction.model": "coulomb", "controller.Kp": 4.0, "controller.Kv": 20.0,
            "reference.filter": False, "predictor.name": "none", "observer.k": 5.0,
            "measurement.delay": 0.2, "solver.horizon": 10.0}
    free = simulate(base)
    assert free.status == "diverged" or free["a_hat"].min() < 0  # the unguarded estimate
    r = simulate({**base, "observer.a_max": 2.0})
    assert r.status == "ok"
    assert r["a_hat"].min() >= 0.0 and r["a_hat"].max() <= 2.0
    assert r["a_hat"][-1] > 0.05  # it left the lower bound again


def test_adaptation_gain_multiplies_the_rate_of_eq32():
    """observer.gamma = M is the reading of eq. (32) fed with u instead of u/M: every rate
    of z is gamma times the law's (the cancellation behind Lemma 1 then no longer holds, so
    it is a candidate reading of the paper's runs, not an estimator)."""
    from fcomp.sim.blocks.observer import observer_rate
    from fcomp.sim.packing import pack

    one, five = (pack(make_params({"observer.gamma": g, "observer.k": 3.0})) for g in (1.0, 5.0))
    for v_hat, u, a_hat, s in ((0.3, 12.0, 0.5, 1.0), (-0.02, -40.0, 0.9, -1.0), (0.0, 3.0, 0.1, 0.0)):
        assert observer_rate(five, v_hat, u, a_hat, s) == pytest.approx(
            5.0 * observer_rate(one, v_hat, u, a_hat, s), rel=1e-15, abs=0.0)
    assert observer_rate(one, 0.3, 12.0, 0.5, 1.0) == pytest.approx(
        3.0 * math.tanh(0.3) * (12.0 / 5.0 - 0.5), rel=1e-15)


@pytest.mark.parametrize("method", ["rk4", "rk4_events"])
def test_bound_on_the_compensation_only_leaves_the_law_free(method):
    """observer.bound_on = "compensation": the estimate of the law may leave [0, a_max]
    (no anti-windup), where the projection keeps it inside."""
    base = {"friction.model": "coulomb", "controller.Kp": 4.0, "controller.Kv": 20.0,
            "reference.filter": False, "predictor.name": "pade1", "observer.k": 5.0,
            "observer.a_max": 0.94, "solver.method": method, "solver.horizon": 3.0,
            "measurement.interp": "hermite"}
    projected = simulate(base)
    clipped = simulate({**base, "observer.bound_on": "compensation"})
    assert projected.status == clipped.status == "ok"
    assert 0.0 <= projected["a_hat"].min() and projected["a_hat"].max() <= 0.94 + 1e-12
    assert clipped["a_hat"].min() < -1.0  # the unfiltered step kicks the free law down


@pytest.mark.parametrize("bad", [math.inf, -math.inf, math.nan])
def test_divergence_check_finds_any_state_that_is_not_finite(bad):
    """fcomp.sim.loop.diverged sums y_j - y_j instead of testing each state: a run stops
    when any one of the 17 states is infinite or NaN, and finite states far beyond any
    physical size (1e308, whose sum would overflow; -0.0; the smallest subnormal) do not
    stop it; |x| or |v| beyond solver.bound does."""
    from fcomp.sim.loop import diverged
    from fcomp.sim.packing import NSTATE, V, X

    bound = 1e9
    for finite in (1e308, -1e308, -0.0, 5e-324):  # 15 states of 1e308 sum to inf
        assert not diverged(tuple(0.0 if j in (X, V) else finite for j in range(NSTATE)),
                            bound)
    small = tuple(0.0 if j in (X, V) else 1e308 for j in range(NSTATE))
    for j in range(NSTATE):
        assert diverged(tuple(bad if k == j else small[k] for k in range(NSTATE)), bound), j
    assert diverged(tuple(2e9 if k == X else small[k] for k in range(NSTATE)), bound)
    assert diverged(tuple(-2e9 if k == V else small[k] for k in range(NSTATE)), bound)
