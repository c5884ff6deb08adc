"""The blocks of Figure 1 one at a time, against answers known independently of fcomp.

Each block's tests are parametrized over its registry (fcomp.model.registry) and look its
expected behaviour up in an oracle table written here from the paper's equations; a new
registered variant without an oracle fails test_every_registered_variant_has_an_oracle.
The functions tested are the ones the kernel runs (the dispatchers take the kernel's
parameter tuple, built here with fcomp.sim.packing.pack).

Predictors: the filter states are integrated here (scipy solve_ivp on the blocks' plain-Python
``py_func``) for v_o = sin(w t), and the output after the transient is compared with the
steady-state response of the transfer function written below from the paper's formulas
(eqs. 23, 24-25, 26, 28, 30-31), not from fcomp's own ``transfer_function``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy import integrate, signal

from fcomp import make_params, simulate
from fcomp.model.friction import lugre, stick_slip
from fcomp.sim.blocks import delay, friction, observer, predictor, reference
from fcomp.sim.packing import pack
from fcomp.model.registry import (DELAY_INTERP, FRICTION, G_FUNCTION, MAX_PREDICTOR_ORDER,
                                  PREDICTOR, REFERENCE)
from fcomp.model.predictor import PREDICTORS as PREDICTOR_DECLARATIONS
from fcomp.model.sign import SIGNS as SIGN_DECLARATIONS

# --------------------------------------------------------------------------------------
# Velocity predictors
# --------------------------------------------------------------------------------------


def pade_eq28(n: int, k: int) -> float:
    """c_k of eq. (28): (2n-k)! n! / ((2n)! k! (n-k)!)."""
    f = math.factorial
    return f(2 * n - k) * f(n) / (f(2 * n) * f(k) * f(n - k))


def paper_coeffs(name: str, Td: float) -> list[float]:
    """Coefficients c_j of v_hat = v_o + sum_j c_j L^j v_o, from the paper's formulas."""
    if name == "euler":  # eq. (23): v_o + T_d dv_o/dt
        return [Td]
    if name == "pade1":  # inverse 1st-order Pade, eq. (28) with n = 1: c_1 T_d
        return [pade_eq28(1, 1) * Td]
    if name == "pade2_eq28":  # eq. (28) with n = 2
        return [pade_eq28(2, 1) * Td, pade_eq28(2, 2) * Td**2]
    if name == "pade2":  # eqs. (30)-(31), Maclaurin: T_d^k / k!
        return [Td, Td**2 / 2.0]
    if name == "general":  # a 3rd-order Maclaurin predictor, eq. (31) with n = 3
        return [Td, Td**2 / 2.0, Td**3 / 6.0]
    raise KeyError(name)


def H_paper(name: str, Td: float, N: float, s):
    """V_hat(s)/V_o(s) with L(s) = sN/(s+N) of eq. (26)."""
    s = np.asarray(s, dtype=complex)
    L = s * N / (s + N)
    if name == "heun":  # (24): V^j = (1 + T_d L) V_o; (25): V_hat = V_o + T_d/2 (L V_o + L V^j)
        Vj = 1.0 + Td * L
        return 1.0 + Td / 2.0 * (L + L * Vj)
    return 1.0 + sum(c * L ** (j + 1) for j, c in enumerate(paper_coeffs(name, Td)))


def H_lti(name: str, Td: float, N: float) -> signal.lti:
    """The same H(s) as an LTI object (polynomials in s), for scipy.signal.lsim."""
    if name == "heun":
        c = [Td, Td**2 / 2.0]  # expanded from (24)-(25): 1 + T_d L + T_d^2/2 L^2
    else:
        c = paper_coeffs(name, Td)
    n = len(c)
    # H = [(s+N)^n + sum_j c_j (sN)^j (s+N)^(n-j)] / (s+N)^n
    num = np.poly1d(np.poly([-N] * n))
    for j, cj in enumerate(c, start=1):
        num = num + cj * N**j * np.poly1d([1.0] + [0.0] * j) * np.poly1d(np.poly([-N] * (n - j)))
    den = np.poly1d(np.poly([-N] * n))
    return signal.lti(num.coeffs, den.coeffs)


def predictor_output(name: str, Td: float, N: float, w: float, t_eval: np.ndarray,
                     fn=None) -> np.ndarray:
    """Integrate the predictor block's filter states for v_o = sin(w t) from rest."""
    if name == "heun":
        f = fn or predictor.heun_prediction.py_func

        def out(t, y):
            return f(math.sin(w * t), y[0], y[1], Td, N)

        def rhs(t, y):
            _, d1, dj = out(t, y)
            return [d1, dj]

        y0 = [0.0, 0.0]
    else:
        f = fn or predictor.cascade_prediction.py_func
        co = tuple(paper_coeffs(name, Td)) if name == "general" else ()
        c = predictor.predictor_coefficients(name, Td, co)
        n = predictor.predictor_order(name, co)

        def out(t, y):
            return f(math.sin(w * t), y[0], y[1], y[2], y[3], c[0], c[1], c[2], c[3], n, N)

        def rhs(t, y):
            _, d1, d2, d3, d4 = out(t, y)
            return [d1, d2, d3, d4]

        y0 = [0.0, 0.0, 0.0, 0.0]
    if N < 1e3:
        sol = integrate.solve_ivp(rhs, (0.0, t_eval[-1]), y0, method="DOP853", t_eval=t_eval,
                                  rtol=1e-11, atol=1e-13)
    else:  # stiff: implicit, with the (constant) Jacobian of the linear filters
        jac = np.column_stack([np.subtract(rhs(0.0, e), rhs(0.0, np.zeros(len(y0))))
                               for e in np.eye(len(y0))])
        sol = integrate.solve_ivp(rhs, (0.0, t_eval[-1]), y0, method="Radau", t_eval=t_eval,
                                  jac=jac, rtol=1e-10, atol=1e-12)
    assert sol.success
    return np.array([out(t, y)[0] for t, y in zip(sol.t, sol.y.T)])


NO_FRICTION = {"friction.model": "none", "observer.compensation": False}

#: Every registered predictor with a transfer function (exact and none are tested apart).
PREDICTORS = [name for name in PREDICTOR if name not in ("exact", "none")]


@pytest.mark.parametrize("name", PREDICTORS)
@pytest.mark.parametrize("Td, N, w", [(0.1, 100.0, 2.0), (0.3, 10.0, 3.0)])
def test_predictor_steady_state_sine_response_is_H_of_jw(name, Td, N, w):
    # transient of the cascade decays like t^2 exp(-N t): negligible after 2.5 s for N >= 10
    t = np.linspace(2.5, 2.5 + 2 * math.pi / w, 400)
    t_eval = np.concatenate([[0.0], t])
    v_hat = predictor_output(name, Td, N, w, t_eval)[1:]
    H = H_paper(name, Td, N, 1j * w)
    expected = abs(H) * np.sin(w * t + np.angle(H))
    assert np.max(np.abs(v_hat - expected)) < 1e-7
    # error against the true advanced signal v(t) = v_o(t + T_d), eq. (19)
    err = v_hat - np.sin(w * (t + Td))
    amp = abs(H - np.exp(1j * w * Td))
    assert np.max(np.abs(err)) == pytest.approx(amp, rel=1e-4, abs=1e-7)


def test_compiled_predictors_equal_their_python_source():
    args = (0.3, 0.1, -0.2, 0.05, 0.01, 0.1, 0.005, 1e-4, 0.0, 3, 50.0)
    assert predictor.cascade_prediction(*args) == pytest.approx(
        predictor.cascade_prediction.py_func(*args), rel=1e-15)
    assert predictor.heun_prediction(0.3, 0.1, 0.4, 0.2, 50.0) == pytest.approx(
        predictor.heun_prediction.py_func(0.3, 0.1, 0.4, 0.2, 50.0), rel=1e-15)


#: Floats of the filters' inputs and states, signed zeros and the infinities among them.
_VALUES = st.floats(allow_nan=False, width=64) | st.sampled_from([0.0, -0.0, math.inf, -math.inf])


@settings(max_examples=200, deadline=None)
@example(n=1, v_o=-0.0, w=[0.0] * 4, c=[1.0, 0.0, 0.0, 0.0], N=1.0)  # the sum is +0, not -0
@given(n=st.integers(0, MAX_PREDICTOR_ORDER), v_o=_VALUES,
       w=st.lists(_VALUES, min_size=4, max_size=4),
       c=st.lists(st.floats(-10.0, 10.0), min_size=4, max_size=4), N=st.floats(1.0, 1e4))
def test_cascade_sum_is_all_four_terms_left_to_right_to_the_bit(n, v_o, w, c, N):
    """The cascade's v_hat is v_o + c_1 d_1 + c_2 d_2 + c_3 d_3 + c_4 d_4 summed left to
    right over all four terms, d_j = 0 and c_j = +0 above the order n (as packed), for
    the compiled block and its Python source, whatever shortcut an order takes: bit for
    bit, -0 and the NaN of inf - inf included."""
    c = [cj if j < n else 0.0 for j, cj in enumerate(c)]
    d, u = [], v_o
    for j in range(MAX_PREDICTOR_ORDER):
        u = N * (u - w[j]) if j < n else 0.0
        d.append(u)
    expected = v_o + c[0] * d[0] + c[1] * d[1] + c[2] * d[2] + c[3] * d[3]
    for fn in (predictor.cascade_prediction, predictor.cascade_prediction.py_func):
        got = fn(v_o, *w, *c, n, N)
        assert np.array(got).tobytes() == np.array([expected, *d]).tobytes()


def test_declared_coefficients_are_the_papers_and_fit_the_kernel():
    """Each predictor's declaration (fcomp.model.predictor) gives the paper's c_j (to
    round-off: eq. 28's factorial ratios are computed here, not written as T_d/2) and the
    order the paper names: eq. (28) n = 1 one filter, n = 2 two; exact and none
    none; heun one, its filter of D v_o (eq. 24). A declaration over MAX_PREDICTOR_ORDER
    is refused by name, not by a broadcast error."""
    co = tuple(paper_coeffs("general", 0.2))
    for v in PREDICTOR_DECLARATIONS:
        if v.name in ("exact", "none", "heun"):
            assert predictor.predictor_order(v.name) == (v.name == "heun")
            continue
        want = paper_coeffs(v.name, 0.2)
        assert predictor.predictor_order(v.name, co) == len(want), v.name
        got = predictor.predictor_coefficients(v.name, 0.2, co)
        assert got[: len(want)] == pytest.approx(want, rel=1e-15), v.name
        # +0 above the order, bit for bit: cascade_prediction's sum relies on it
        assert got[len(want):].tobytes() == bytes(8 * (len(got) - len(want))), v.name
    too_long = tuple(range(1, MAX_PREDICTOR_ORDER + 2))
    with pytest.raises(ValueError, match="MAX_PREDICTOR_ORDER"):
        predictor.predictor_coefficients("general", 0.2, too_long)


@pytest.mark.parametrize("name, bound", [
    ("euler", lambda Td, w: 0.5 * Td**2 * w**2),  # eq. (46): T_d^2/2 max|d2 v_o/dt2|
    ("heun", lambda Td, w: Td**3 * w**3 / 6.0),  # next Taylor remainder for 2nd order
    ("pade2", lambda Td, w: Td**3 * w**3 / 6.0),
])
def test_prediction_error_within_taylor_bound_for_a_fast_filter(name, bound):
    """With N >> w (filter error ~ T_d w^2/N) the derivative is near ideal and the Taylor
    remainder bounds of eqs. (43)-(46) hold for v_o = sin(w t): |e_v| <= T_d^(n+1) w^(n+1)/(n+1)!."""
    Td, N, w = 0.3, 1e4, 2.0
    assert abs(H_paper(name, Td, N, 1j * w) - np.exp(1j * w * Td)) < bound(Td, w)
    t = np.linspace(0.5, 0.5 + math.pi / w, 200)
    v_hat = predictor_output(name, Td, N, w, np.concatenate([[0.0], t]))[1:]
    assert np.max(np.abs(v_hat - np.sin(w * (t + Td)))) < bound(Td, w)


def test_second_order_predictors_beat_first_order_in_the_closed_loop():
    """Tables 2-3 discussion: Heun and the 2nd-order inverse give nearly the same prediction
    (their transfer functions are equal, so in the kernel they differ by rounding only), and
    both predict a slow motion better than Euler."""
    base = {**NO_FRICTION, "reference.kind": "sine", "reference.frequency": 0.3,
            "measurement.delay": 0.1, "solver.horizon": 6.0}
    runs = {name: simulate({**base, "predictor.name": name}) for name in ("euler", "heun", "pade2")}
    late = runs["euler"].t > 2.0  # after the filters' and the loop's transients
    scale = np.max(np.abs(runs["euler"]["v"]))
    assert np.max(np.abs(runs["heun"]["v_hat"] - runs["pade2"]["v_hat"])) < 1e-9 * scale
    err = {name: np.max(np.abs(r["e_v"][late])) for name, r in runs.items()}
    assert err["pade2"] < 0.5 * err["euler"], err


def test_fcomp_transfer_function_helper_matches_paper():
    s = 1j * np.logspace(-1, 3, 30)
    for name in PREDICTORS:
        co = tuple(paper_coeffs(name, 0.2)) if name == "general" else ()
        got = predictor.transfer_function(name, 0.2, 30.0, s, co)
        assert np.allclose(got, H_paper(name, 0.2, 30.0, s), rtol=1e-12), name


@pytest.mark.parametrize("name", PREDICTORS)
def test_predictor_inside_closed_loop_is_H_applied_to_logged_v_o(name):
    """No friction, no compensation: the loop is linear and v_hat = H(s) v_o exactly.

    With log_interval = step and a delay of whole steps, the kernel's v_o between samples is
    the linear interpolation of the logged samples, which is what lsim assumes; the only
    differences are RK4's local error on the filters (h N = 0.01) and rounding.
    """
    Td, N = 0.2, 100.0
    over = {**NO_FRICTION, "predictor.name": name, "predictor.N": N, "measurement.delay": Td,
            "solver.horizon": 2.0, "solver.step": 1e-4, "solver.log_interval": 1e-4}
    if name == "general":
        over["predictor.coeffs"] = paper_coeffs("general", Td)
    r = simulate(over)
    assert r.status == "ok"
    _, y, _ = signal.lsim(H_lti(name, Td, N), r["v_o"], r.t)
    scale = np.max(np.abs(r["v"]))
    assert np.max(np.abs(r["v_hat"] - y)) < 1e-7 * scale
    assert np.max(np.abs(r["e_v"] - (r["v"] - y))) < 1e-7 * scale
    assert np.max(np.abs(r["e_v"])) > 1e-3 * scale  # the prediction is not exact


def test_exact_and_none_predictors_in_closed_loop():
    base = {**NO_FRICTION, "measurement.delay": 0.1, "solver.horizon": 1.0}
    ex = simulate({**base, "predictor.name": "exact"})
    assert np.all(ex["v_hat"] == ex["v"]) and np.all(ex["e_v"] == 0.0)
    no = simulate({**base, "predictor.name": "none"})
    assert np.all(no["v_hat"] == no["v_o"])


# --------------------------------------------------------------------------------------
# Observer functions g, Remark 1
# --------------------------------------------------------------------------------------

G_CODES = list(G_FUNCTION.items())


@pytest.mark.parametrize("gname, code", G_CODES)
@pytest.mark.parametrize("k, alpha, mu", [(1.0, 1.0, 2.0), (5.0, 2.5, 1.5), (0.3, 0.4, 0.7)])
def test_g_prime_is_derivative_of_g(gname, code, k, alpha, mu):
    """The declared slope is the declared value's derivative (central differences), and
    the compiled g and g', apart and from the one dispatch the plain-RK4 kernel calls, are
    the declared laws to the bit."""
    from fcomp.model.observer_g import G_FUNCTIONS

    g = next(g for g in G_FUNCTIONS if g.code == code)
    for v in (-3.0, -0.7, -0.01, -0.0, 0.0, 0.02, 0.5, 2.0, 4.0):
        want = np.array([g.value(v, k, alpha, mu), g.slope(v, k, alpha, mu)]).tobytes()
        assert np.array([observer.g_value(code, v, k, alpha, mu),
                         observer.g_prime(code, v, k, alpha, mu)]).tobytes() == want
        assert np.array(observer.g_value_and_slope(code, v, k, alpha, mu)).tobytes() == want
        if v == 0.0:  # abs and power (mu < 1) have no derivative there
            continue
        hstep = 1e-6 * max(1.0, abs(v))
        fd = (g.value(v + hstep, k, alpha, mu) - g.value(v - hstep, k, alpha, mu)) / (2 * hstep)
        assert g.slope(v, k, alpha, mu) == pytest.approx(fd, rel=1e-6, abs=1e-8)


def test_a_g_code_of_no_function_gives_nan():
    """An observer code that no module of fcomp.model.observer_g declares does not fall
    through to another function's law: g and g' are NaN, so its runs diverge."""
    code = len(G_CODES) + 7
    assert math.isnan(observer.g_value(code, 0.3, 1.0, 1.0, 2.0))
    assert math.isnan(observer.g_prime(code, 0.3, 1.0, 1.0, 2.0))
    both = observer.g_value_and_slope(code, 0.3, 1.0, 1.0, 2.0)
    assert len(both) == 2 and all(math.isnan(x) for x in both)


@pytest.mark.parametrize("gname, code", G_CODES)
def test_g_closed_forms(gname, code):
    k, alpha, mu = 2.0, 1.5, 3.0
    v = np.array([-2.0, -0.3, 0.0, 0.4, 1.7])
    expected = {
        "lncosh": k * np.log(np.cosh(alpha * v)),
        "power": k * np.abs(v) ** mu,
        "quadratic": 0.5 * k * v**2,
        "abs": k * np.abs(v),
    }[gname]
    got = [observer.g_value(code, float(x), k, alpha, mu) for x in v]
    assert np.allclose(got, expected, rtol=1e-13, atol=1e-15)
    assert observer.g_value(code, 0.0, k, alpha, mu) == 0.0  # z(0) = g(0) gives a_hat(0) = 0


@settings(max_examples=60, deadline=None)
@given(code=st.sampled_from([c for _, c in G_CODES]),
       v=st.one_of(st.just(0.0), st.floats(1e-9, 1e6), st.floats(-1e6, -1e-9)),
       k=st.floats(0.0, 100.0), alpha=st.floats(0.01, 10.0), mu=st.floats(0.05, 5.0))
def test_sector_condition_remark1(code, v, k, alpha, mu):
    """g'(v) sgn(v) >= 0 for every admissible g (Remark 1), and g >= 0."""
    gp = observer.g_prime(code, v, k, alpha, mu)
    sg = friction.sgn(v)
    assert math.isfinite(gp)
    assert gp * sg >= 0.0
    assert observer.g_value(code, v, k, alpha, mu) >= 0.0


@pytest.mark.parametrize("v", [50.0, 800.0, 1e5, -1e8])
def test_lncosh_is_stable_for_large_speed(v):
    """ln cosh(a) = |a| - ln 2 + ln(1 + e^{-2|a|}); math.cosh itself overflows at |a| > 710."""
    k, alpha = 3.0, 1.0
    g = observer.g_value(G_FUNCTION["lncosh"], v, k, alpha, 2.0)
    assert math.isfinite(g)
    assert g == pytest.approx(k * (abs(v) - math.log(2.0)), rel=1e-15)
    assert observer.g_prime(G_FUNCTION["lncosh"], v, k, alpha, 2.0) == pytest.approx(
        k * math.copysign(1.0, v), rel=1e-15)


# --------------------------------------------------------------------------------------
# Friction
# --------------------------------------------------------------------------------------

FC, FS, VS = 4.0, 4.7, 1e-3


def test_stribeck_curve_eq70():
    assert lugre.stribeck(0.0, FC, FS, VS) == FS  # break-away level at rest
    assert lugre.stribeck(VS, FC, FS, VS) == pytest.approx(FC + (FS - FC) / math.e)
    assert lugre.stribeck(-VS, FC, FS, VS) == pytest.approx(FC + (FS - FC) / math.e)
    for v in (30 * VS, -30 * VS, 1.0):  # v >> v_s: Coulomb level
        assert lugre.stribeck(v, FC, FS, VS) == pytest.approx(FC, abs=1e-12)
    # eq. (71) at rest: h(0) sgn(0) = 0; far from rest: (Fc) sgn(v) + Fv v
    assert lugre.steady_force(0.0, FC, FS, VS, 0.4) == 0.0
    assert lugre.steady_force(-0.5, FC, FS, VS, 0.4) == pytest.approx(-FC - 0.2)


def _lugre(v, u, z, Fc, Fs, Fv, v_s, sigma0, sigma1, band):  # eqs. (68)-(70)
    hv = Fc + (Fs - Fc) * math.exp(-((v / v_s) ** 2))
    zdot = v - sigma0 * abs(v) / hv * z
    return sigma0 * z + sigma1 * zdot + Fv * v, zdot


#: (F, dz_d/dt) of the paper's friction models and their variants, written from the
#: paper's equations; a model outside the paper is checked against its own equation in its
#: own test file (tests/test_dahl.py)
_ORACLES = {
    "none": lambda v, u, z, Fc, Fs, Fv, *_: (0.0, 0.0),
    "coulomb": lambda v, u, z, Fc, *_: (Fc * float(np.sign(v)), 0.0),  # eq. (2), sgn(0) = 0
    "coulomb_viscous": lambda v, u, z, Fc, Fs, Fv, *_: (Fc * float(np.sign(v)) + Fv * v, 0.0),
    "lugre": _lugre,
    # Karnopp: inside the band, balance u up to Fs
    "stick_slip": lambda v, u, z, Fc, Fs, Fv, v_s, sigma0, sigma1, band: (
        (min(max(u, -Fs), Fs) if abs(v) < band else Fc * float(np.sign(v))), 0.0),
}


def test_every_friction_model_has_an_oracle():
    """A registered model is checked against its equation here or in tests/test_<name>.py,
    a file whose text names the model in a config and calls the compiled law
    (friction.friction_force): this reads the file, it cannot judge its oracle."""
    def own_test(name: str) -> bool:
        path = Path(__file__).parent / f"test_{name}.py"
        text = path.read_text() if path.is_file() else ""
        return f'"friction.model": "{name}"' in text and "friction.friction_force(" in text

    own = {name for name in FRICTION if own_test(name)}
    assert set(FRICTION) == set(_ORACLES) | own, set(FRICTION) - set(_ORACLES) - own


@pytest.mark.parametrize("name", sorted(_ORACLES))
@pytest.mark.parametrize("v, u, z", [(0.0, 2.0, 0.0), (5e-5, -4.6, 1e-6), (0.0, 10.0, -3e-5),
                                     (2e-3, 2.0, 3e-5), (-0.3, 10.0, -4e-5)])
def test_friction_force_of_every_model_is_its_equation(name, v, u, z):
    over = {"friction.model": name, "friction.fc_ramp": 0.5, "friction.fc_step": 1.0,
            "friction.fc_step_time": 0.5}
    p = pack(make_params(over))
    for t in (0.2, 0.7):  # Fc(t) = 4 + 0.5 t, plus 1 after 0.5 s
        Fc = 4.0 + 0.5 * t + (1.0 if t >= 0.5 else 0.0)
        F, zdot = friction.friction_force(p, t, v, u, z)
        exp_F, exp_zdot = _ORACLES[name](v, u, z, Fc, 4.7, 0.4, 1e-3, 1e5, math.sqrt(1e5),
                                         1e-4)
        assert F == pytest.approx(exp_F, rel=1e-12, abs=1e-12)
        assert zdot == pytest.approx(exp_zdot, rel=1e-12, abs=1e-15)


def test_lugre_exact_bristle_step_solves_eq68_at_held_velocity():
    """z(tau) of eq. (68) with v held: the exponential solution, against solve_ivp."""
    p = pack(make_params({"friction.model": "lugre"}))
    for v, z0, tau in ((2e-3, 0.0, 1e-3), (-0.1, 3e-5, 5e-4), (1e-5, -2e-5, 2e-3)):
        got = friction.bristle_exact(p, z0, v, tau, 4.0)
        sol = integrate.solve_ivp(
            lambda t, z: [lugre.zdot(v, z[0], 4.0, 4.7, 1e-3, 1e5)],
            (0, tau), [z0], method="Radau", rtol=1e-11, atol=1e-15)
        assert got == pytest.approx(sol.y[0, -1], rel=1e-7, abs=1e-13)
    assert friction.bristle_exact(p, 1e-6, 0.0, 1e-3, 4.0) == 1e-6  # at rest: z holds


def test_sgn_and_coulomb_at_zero():
    assert friction.sgn(0.0) == 0.0  # Simulink's Coulomb and Viscous Friction block
    assert friction.sgn(1e-300) == 1.0 and friction.sgn(-1e-300) == -1.0


@pytest.mark.parametrize("v, u, expected", [
    (0.0, 2.0, 2.0),  # stick: friction balances the applied force exactly
    (5e-5, -4.6, -4.6),  # inside the band, below break-away
    (0.0, 10.0, FS),  # break-away: friction saturates at the stick level Fs
    (-5e-5, -10.0, -FS),
    (2e-4, 2.0, FC),  # slip: Coulomb level with the sign of v, whatever u is
    (-0.3, 10.0, -FC),
])
def test_karnopp_stick_and_slip(v, u, expected):
    kp = pack(make_params({"friction.model": "stick_slip", "friction.Fc": FC,
                           "friction.Fs": FS, "friction.stick_band": 1e-4}))
    F, _ = stick_slip.force(kp, FC, v, u, 0.0)
    assert F == pytest.approx(expected, rel=1e-15)
    if abs(v) < 1e-4 and abs(u) <= FS:
        assert u - F == 0.0  # no net force: the mass stays stuck


# --------------------------------------------------------------------------------------
# The sign of the compensation (fcomp.model.sign)
# --------------------------------------------------------------------------------------

def _bits(x: float) -> int:
    """The bits of the double x (so that 0.0 and -0.0 differ)."""
    return int(np.float64(x).view(np.int64))


@pytest.mark.parametrize("decl", SIGN_DECLARATIONS, ids=lambda s: s.name)
def test_each_sign_compiles_to_its_law_and_tends_to_sgn(decl):
    """The compiled sign is the declared law to the bit. A sign that declares a dead band
    takes sgn(v) outside it and 0 inside it, the edges included (the mode rk4_events
    makes of it, fcomp.sim.events); one that declares none is told smooth. Every sign,
    compiled, tends to sgn(v) as eps -> 0 (docs/model.md, "The sign at 0")."""
    eps = 1e-3
    p = pack(make_params({"observer.sign": decl.name, "observer.sign_eps": eps}))
    for v in (-1.0, -2 * eps, -eps, -0.5 * eps, -0.0, 0.0, 1e-300, 0.5 * eps, eps,
              1.0001 * eps, 3.0):
        assert _bits(observer.compensation_sign(p, v)) == _bits(decl.value(v, eps))
        if decl.band is not None:
            inside = abs(v) <= decl.band(eps)
            assert decl.value(v, eps) == (0.0 if inside else math.copysign(1.0, v))
    assert observer.sign_is_smooth(p) == (decl.band is None)
    if decl.band is not None:
        assert observer.sign_band(p) == decl.band(eps) >= 0.0
    for eps in (1e-6, 1e-9, 1e-12):
        p = pack(make_params({"observer.sign": decl.name, "observer.sign_eps": eps}))
        for v in (-0.3, -1e-4, 0.02, 1.0):
            assert observer.compensation_sign(p, v) == pytest.approx(math.copysign(1.0, v),
                                                                     abs=10 * eps)


def test_a_sign_code_of_no_sign_gives_nan():
    """A sign code that no module of fcomp.model.sign declares does not fall through to
    another sign's law: the sign and its band are NaN, so its runs diverge, at any v_hat
    (inside or outside a band), and it is not taken for a smooth sign."""
    p = pack(make_params({}))
    for code in (len(SIGN_DECLARATIONS) + 7, 64, 1000, -1):
        q = p._replace(observer_sign=code)
        for v in (-0.3, -0.0, 0.0, 1e-300, 0.3):
            assert math.isnan(observer.compensation_sign(q, v))
        assert math.isnan(observer.sign_band(q))
        assert not observer.sign_is_smooth(q)

# --------------------------------------------------------------------------------------
# Reference waveforms
# --------------------------------------------------------------------------------------


def _reference_oracle(kind, t, A=2.0, start=0.5, P=4.0, f=0.25):
    """r(t) of each reference kind, from its definition."""
    if kind == "step":
        return A if t >= start else 0.0
    if kind == "square":  # +A on the first half period, -A on the second
        return A if (t % P) < P / 2 else -A
    if kind == "triangle":  # 0 at t = 0, rising with slope 4A/P, peaks +-A at P/4, 3P/4
        ph = (t / P) % 1.0
        if ph <= 0.25:
            return 4 * A * ph
        return 2 * A - 4 * A * ph if ph <= 0.75 else 4 * A * ph - 4 * A
    if kind == "sine":
        return A * math.sin(2 * math.pi * f * t)
    if kind == "ramp":  # slope A from the start instant
        return A * (t - start) if t >= start else 0.0
    raise KeyError(kind)


@pytest.mark.parametrize("kind", list(REFERENCE))
def test_reference_waveforms_at_known_instants(kind):
    for t in (0.0, 0.3, 0.49, 0.5, 1.0, 1.99, 2.0, 2.7, 3.0, 3.5, 4.0, 5.0, 9.3):
        got = reference.reference(REFERENCE[kind], t, 2.0, 0.5, 4.0, 0.25)
        assert got == pytest.approx(_reference_oracle(kind, t), abs=1e-12), (kind, t)


@pytest.mark.parametrize("kind", list(REFERENCE))
def test_step_like_references_are_held_over_a_steps_stages(kind):
    """The kernel reads r through reference_signal: steps and square waves at the major
    step (Simulink's Step block in a fixed-step run), every other kind at the stage time."""
    p = pack(make_params({"reference.kind": kind, "reference.amplitude": 2.0,
                          "reference.start": 0.5, "reference.period": 4.0,
                          "reference.frequency": 0.25}))
    t_major, t_stage = 0.4995, 0.5005
    held = kind in ("step", "square")
    expected = _reference_oracle(kind, t_major if held else t_stage)
    assert reference.reference_signal(p, t_stage, t_major) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("kind", list(REFERENCE))
def test_a_references_edges_are_where_its_definition_jumps_or_bends(kind):
    """next_edge (the event method's segment ends) against the oracle's waveform: r or its
    slope jumps at each edge it gives (a second difference across it of order h or more)
    and nowhere between two (of order h^2 on a grid of step h, whose stencils would catch
    any jump or bend: one of them holds it within h/2 of its centre), and the compiled
    signal is the declared law to the bit."""
    from fcomp.model.reference import REFERENCES

    decl = next(r for r in REFERENCES if r.name == kind)
    p = pack(make_params({"reference.kind": kind, "reference.amplitude": 2.0,
                          "reference.start": 0.5, "reference.period": 4.0,
                          "reference.frequency": 0.25}))
    edges, t = [], 0.0
    while True:
        t = reference.next_edge(p, t)
        if t >= 9.0:
            break
        edges.append(t)
    expected = {"step": [0.5], "ramp": [0.5], "sine": [],
                "square": [2.0, 4.0, 6.0, 8.0], "triangle": [1.0, 3.0, 5.0, 7.0]}[kind]
    assert edges == pytest.approx(expected, abs=1e-12)
    h = 5e-4  # second differences: below A (2 pi f)^2 h^2 = 1.3e-6 where smooth; at least
    # (slope jump) h / 2 = 5e-4 (the ramp's) within h/2 of a bend, more at a jump

    def bend(t):
        return abs(_reference_oracle(kind, t - h) - 2 * _reference_oracle(kind, t)
                   + _reference_oracle(kind, t + h))

    for e in expected:
        assert bend(e + h / 4) > 1e-4, (kind, e)
    bounds = [0.0, *expected, 9.0]
    for a, b in zip(bounds[:-1], bounds[1:]):
        for t in np.arange(a + 2 * h, b - 2 * h, h):
            assert bend(t) < 1e-5, (kind, t)
        for t in np.linspace(a, b, 23)[1:-1]:
            assert reference.reference(REFERENCE[kind], t, 2.0, 0.5, 4.0, 0.25) == \
                decl.signal(t, 2.0, 0.5, 4.0, 0.25)


def test_a_reference_code_of_no_signal_gives_nan():
    """A reference code that no module of fcomp.model.reference declares does not fall
    through to another reference (the ramp, say): r is NaN, and it has no edge."""
    code = len(REFERENCE) + 7
    assert math.isnan(reference.reference(code, 1.0, 2.0, 0.5, 4.0, 0.25))
    p = pack(make_params({}))._replace(reference_kind=code)
    assert reference.next_edge(p, 0.0) == math.inf


def test_reference_filter_is_first_order_eq67():
    """r_f of H_p(s) = 1/(1 + s/w_pc) on a unit step: 1 - exp(-w_pc t)."""
    w_pc = 3.0
    sol = integrate.solve_ivp(
        lambda t, y: [reference.reference_filter_rate.py_func(1.0, y[0], w_pc)],
        (0, 2.0), [0.0], rtol=1e-11, atol=1e-13, dense_output=True)
    t = np.linspace(0, 2, 9)
    assert np.allclose(sol.sol(t)[0], 1 - np.exp(-w_pc * t), atol=1e-9)


# --------------------------------------------------------------------------------------
# Delay line
# --------------------------------------------------------------------------------------


#: Per interpolation: a function class on which it is exact, and one on which it is not,
#: with that one's interpolation error bound: h^2/8 max|f''| for linear, h^4/384 max|f^(4)|
#: for cubic Hermite.
DELAY_ORACLES = {
    "linear": ((lambda t: 0.3 - 2.0 * t, lambda t: -2.0),
               (lambda t: t**2, lambda t: 2 * t), lambda h: h**2 / 8 * 2),
    "hermite": ((lambda t: 1.0 - t + 0.5 * t**2 - 3.0 * t**3, lambda t: -1 + t - 9.0 * t**2),
                (lambda t: t**4, lambda t: 4 * t**3), lambda h: h**4 / 384 * 24),
}


def _ring_values(f, df, q_values, interp, h=0.01, size=7, n=30):
    """Fill the kernel's ring buffer buf[slot, column] (value column 0, derivative column
    1; the ring wraps several times, the newest sample n - 1 in slot (n - 1) % size) and
    read it at the fractional sample indices q through ring_slots/ring_value, as the
    kernel's measure() does."""
    buf = np.zeros((size, 2))
    for i in range(n):
        buf[i % size] = f(i * h), df(i * h)
    i_new = n - 1
    out = []
    for q in q_values:
        j0, j1, w = delay.ring_slots(q, i_new, i_new % size, size)
        out.append(delay.ring_value(buf, 0, 1, j0, j1, w, h, DELAY_INTERP[interp]))
    return np.array(out)


@pytest.mark.parametrize("interp", list(DELAY_INTERP))
def test_delay_interpolation_exact_on_its_polynomial_class(interp):
    (f, df), _, _ = DELAY_ORACLES[interp]
    q = np.linspace(29 - 7 + 1.5, 29.0, 23)  # the live part of the ring
    got = _ring_values(f, df, q, interp)
    assert np.allclose(got, [f(x * 0.01) for x in q], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("interp", list(DELAY_INTERP))
def test_delay_interpolation_not_exact_beyond_its_class_but_within_its_bound(interp):
    """So that the exactness test above can fail."""
    _, (f, df), bound = DELAY_ORACLES[interp]
    h = 0.01
    q = np.linspace(23.5, 29.0, 45)
    errs = np.abs(_ring_values(f, df, q, interp, h=h) - [f(x * h) for x in q])
    assert 1e-3 * bound(h) < errs.max() <= bound(h) * (1 + 1e-6)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=4, max_size=4), st.floats(1e-6, 1.0))
def test_ring_value_half_step_is_hermite_bit_for_bit(values, h):
    """The constant weights ring_value takes at w = 1/2 give hermite's value at w = 1/2 to
    the bit, so that the short cut changes no log (tests/test_golden.py checks the logs)."""
    a, da, b, db = values
    buf = np.array([[a, da], [b, db]])
    got = delay.ring_value(buf, 0, 1, 0, 1, 0.5, h, DELAY_INTERP["hermite"])
    assert got == delay.hermite.py_func(a, da * h, b, db * h, 0.5)
    assert math.copysign(1.0, got) == math.copysign(1.0, delay.hermite.py_func(
        a, da * h, b, db * h, 0.5))


def test_every_registered_variant_has_an_oracle():
    """A variant registered without an oracle here would be tested by nothing above."""
    for name in PREDICTORS:
        H_paper(name, 0.1, 100.0, 1j)
    assert set(DELAY_ORACLES) == set(DELAY_INTERP)
    for kind in REFERENCE:
        _reference_oracle(kind, 1.0)
