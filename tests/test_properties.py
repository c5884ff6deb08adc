"""Property tests (hypothesis): random valid parameter sets run, invariants of the metrics
hold, the no-friction loop is the delay-free linear loop, invalid input is named.

Few examples and short horizons keep this file at a few seconds.
"""

from __future__ import annotations

import math
import string

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy import signal

from fcomp import ParameterError, make_params, simulate
from fcomp.sim.metrics import result_metrics, rise_time, settling_time, step_metrics
from fcomp.model.params import Metrics, field_names
from fcomp.model.registry import (CONTROLLER, DELAY_INTERP, FRICTION, G_FUNCTION,
                                  MAX_PREDICTOR_ORDER, METHOD, PREDICTOR, REFERENCE)

FEW = settings(max_examples=20, deadline=None,
               suppress_health_check=[HealthCheck.too_slow])


@st.composite
def valid_params(draw):
    step = draw(st.sampled_from([1e-3, 5e-4, 1e-4]))
    horizon = 3.0 if step >= 5e-4 else 1.0
    pred = draw(st.sampled_from(sorted(PREDICTOR)))
    p = {
        "friction.model": draw(st.sampled_from(sorted(FRICTION))),
        "predictor.name": pred,
        "predictor.N": draw(st.floats(0.3, 300.0)),
        "observer.g": draw(st.sampled_from(sorted(G_FUNCTION))),
        "observer.k": draw(st.floats(0.0, 20.0)),
        "observer.alpha": draw(st.floats(0.1, 5.0)),
        "observer.mu": draw(st.floats(0.5, 3.0)),
        "observer.compensation": draw(st.booleans()),
        "measurement.delay": draw(st.integers(0, int(round(0.3 / step)))) * step,
        "measurement.interp": draw(st.sampled_from(sorted(DELAY_INTERP))),
        "controller.form": draw(st.sampled_from(sorted(CONTROLLER))),
        "reference.kind": draw(st.sampled_from(sorted(REFERENCE))),
        "reference.filter": draw(st.booleans()),
        "solver.method": draw(st.sampled_from(sorted(METHOD))),
        "solver.step": step,
        "solver.horizon": horizon,
        "solver.log_interval": 0.01,
    }
    if pred == "general":
        n = draw(st.integers(1, MAX_PREDICTOR_ORDER))
        p["predictor.coeffs"] = draw(st.lists(st.floats(-0.1, 0.3), min_size=n, max_size=n))
    if draw(st.booleans()):
        p["observer.a_max"] = draw(st.floats(0.1, 5.0))
    return p


@FEW
@given(valid_params())
def test_random_valid_parameters_simulate_ok_or_diverged(p):
    """Every valid parameter set runs to the end or stops with a status: diverged, or under
    rk4_events chattering (switching instants that accumulate, docs/model.md)."""
    r = simulate(p)
    assert math.isnan(r.t_fail) == (r.status == "ok")
    t = r.t
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    if r.status == "ok":
        assert math.isclose(t[-1], p["solver.horizon"], rel_tol=1e-9)
        for name, col in r.data.items():
            assert np.all(np.isfinite(col)), name
    elif r.status == "chattering":  # stopped where the switching instants accumulate
        assert p["solver.method"] == "rk4_events"
        assert 0.0 <= r.t_fail <= p["solver.horizon"] + 1e-12
    else:
        assert r.status == "diverged"
        assert t[-1] < r.t_fail <= p["solver.horizon"] + 1e-12
        assert all(math.isnan(v) for v in result_metrics(r).values())
        # the same run with a looser bound leaves it later, or not at all
        looser = simulate({**p, "solver.bound": 10.0 * p.get("solver.bound", 1e6)})
        assert looser.status == "ok" or looser.t_fail >= r.t_fail


@FEW
@given(kp=st.floats(1.0, 8.0), kv=st.floats(5.0, 30.0),
       delay=st.integers(0, 300), kind=st.sampled_from(["step", "sine", "ramp"]),
       form=st.sampled_from(["step", "ramp"]), filt=st.booleans())
def test_a_loop_without_switches_is_the_same_under_rk4_and_rk4_events(kp, kv, delay, kind,
                                                                      form, filt):
    """Without friction and without compensation nothing switches, so the event-located
    method has no event to locate and must integrate the loop as plain RK4 with Hermite
    delays does (docs/model.md): the same log to 1e-9, whatever the gains, the delay (a
    multiple of the step, 0 to 0.3 s), the reference and the controller form."""
    p = {"friction.model": "none", "observer.compensation": False,
         "controller.Kp": kp, "controller.Kv": kv, "controller.form": form,
         "reference.kind": kind, "reference.filter": filt,
         "measurement.delay": delay * 1e-3, "measurement.interp": "hermite",
         "solver.step": 1e-3, "solver.horizon": 2.0, "solver.log_interval": 0.01}
    a = simulate({**p, "solver.method": "rk4"})
    b = simulate({**p, "solver.method": "rk4_events"})
    assert a.status == b.status == "ok"
    for name in ("x", "v", "u", "x_o"):
        scale = max(1.0, float(np.max(np.abs(a.data[name]))))
        assert np.max(np.abs(a.data[name] - b.data[name])) <= 1e-9 * scale, name


@st.composite
def second_order_response(draw):
    zeta = draw(st.floats(0.05, 3.0))
    wn = draw(st.floats(0.5, 20.0))
    gain = draw(st.floats(0.2, 5.0)) * draw(st.sampled_from([1.0, -1.0]))
    t = np.linspace(0.0, 40.0 / min(zeta * wn, wn / max(zeta, 1.0) / 2) + 1.0, 2001)
    _, y = signal.step(signal.lti([gain * wn**2], [1.0, 2 * zeta * wn, wn**2]), T=t)
    return t, y, gain


@settings(max_examples=25, deadline=None)
@given(second_order_response(), st.floats(0.005, 0.08),
       st.sampled_from([(0.1, 0.9), (0.05, 0.95), (0.2, 0.8)]))
def test_metric_invariants_on_linear_step_responses(resp, band, limits):
    """rise <= settling whenever the band is narrower than 1 - rise_high (a sample below
    rise_high*y_ss is outside the band, so settling comes after the rise_high crossing);
    both lie within the horizon; the times do not depend on the response's scale."""
    t, y, gain = resp
    assume(band < 1 - limits[1])
    conv = Metrics(rise_low=limits[0], rise_high=limits[1], settle_band=band)
    m = step_metrics(t, y, gain * np.ones_like(t), y, np.zeros_like(t), conv, gain)
    assert math.isclose(m["steady_state"], gain, rel_tol=1e-6)
    assert 0.0 <= m["settling_time"] <= t[-1]
    if not math.isnan(m["rise_time"]):
        assert 0.0 <= m["rise_time"] <= m["settling_time"] + 1e-12
    # scaling the response does not change the times
    m2 = step_metrics(t, 3 * y, 3 * gain * np.ones_like(t), y, np.zeros_like(t), conv, gain)
    for key in ("rise_time", "settling_time", "overshoot"):  # (peak_time: argmax of a
        a, b = m[key], m2[key]                                 # plateau is rounding-bound)
        assert (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=1e-9,
                                                                 abs_tol=1e-12), key


@FEW
@given(
    delay_steps=st.integers(1, 300),
    amplitude=st.floats(0.1, 3.0) | st.floats(-3.0, -0.1),
    Kp=st.floats(3.0, 8.0), Kv=st.floats(10.0, 30.0), w_pc=st.floats(3.0, 10.0),
    pred=st.sampled_from(sorted(set(PREDICTOR) - {"general"})),
    g=st.sampled_from(sorted(G_FUNCTION)), k=st.floats(0.0, 20.0),
    interp=st.sampled_from(sorted(DELAY_INTERP)),
)
def test_no_friction_response_independent_of_delay_and_settles_at_amplitude(
        delay_steps, amplitude, Kp, Kv, w_pc, pred, g, k, interp):
    """Without friction and compensation the Smith predictors make x(t) the delay-free
    response of eq. (63) x H_p(s) (reconstruction.md, Figure 1), whatever T_d is; its final
    value is the amplitude (H_p(0) = T_0(0) = 1, residual < 1e-4 after 5 s)."""
    h = 1e-3
    base = {"friction.model": "none", "observer.compensation": False,
            "reference.amplitude": amplitude, "controller.Kp": Kp, "controller.Kv": Kv,
            "reference.w_pc": w_pc, "solver.step": h, "solver.horizon": 5.0,
            "predictor.name": pred, "observer.g": g, "observer.k": k,
            "measurement.interp": interp}
    x0 = simulate({**base, "measurement.delay": 0.0})["x"]
    r = simulate({**base, "measurement.delay": delay_steps * h})
    assert r.status == "ok"
    assert np.max(np.abs(r["x"] - x0)) < 1e-9 * max(1.0, abs(amplitude))
    assert abs(r["x"][-1] - amplitude) < 1e-3 * abs(amplitude)
    # x_o is x delayed by exactly delay_steps samples (log interval = step)
    n = delay_steps
    assert np.max(np.abs(r["x_o"][n:] - r["x"][:-n])) < 1e-12 * max(1.0, abs(amplitude))


@FEW
@given(delay_steps=st.integers(1, 300), g=st.sampled_from(["lncosh", "power", "quadratic"]),
       k=st.floats(0.5, 20.0))
def test_exact_velocity_observer_without_friction_keeps_zero_estimate(delay_steps, g, k):
    """Eq. (6) with a_c = 0 and a_hat(0) = 0: a_hat(t) = 0 for all t when v_hat = v, so the
    compensated loop equals the uncompensated one (up to RK4's error in z - g(v)).

    g = k|v| is left out: g' jumps at v = 0 where the mass starts, so RK4's first step
    leaves an O(h) residue in z - g(v) (~4e-5 k at h = 1e-3), which then decays as e^{-kt}.
    """
    h = 1e-3
    base = {"friction.model": "none", "predictor.name": "exact", "observer.g": g,
            "observer.k": k, "measurement.delay": delay_steps * h, "solver.step": h,
            "solver.horizon": 3.0}
    r = simulate({**base, "observer.compensation": True})
    free = simulate({**base, "observer.compensation": False})
    assert np.max(np.abs(r["a_hat"])) < 1e-6
    assert np.max(np.abs(r["x"] - free["x"])) < 1e-6


# --------------------------------------------------------------------------------------
# Invalid input
# --------------------------------------------------------------------------------------

_NONFINITE = st.sampled_from([math.nan, math.inf, -math.inf])
POSITIVE = ["plant.M", "predictor.N", "friction.v_s", "friction.sigma0", "reference.period",
            "reference.frequency", "reference.w_pc", "solver.step", "solver.horizon",
            "controller.Kp", "controller.Kv"]
NONNEG = ["friction.Fc", "friction.Fs", "friction.Fv", "friction.sigma1", "observer.k",
          "measurement.delay", "measurement.noise_v"]
NAMES = {"friction.model": FRICTION, "predictor.name": PREDICTOR, "observer.g": G_FUNCTION,
         "reference.kind": REFERENCE, "measurement.interp": DELAY_INTERP,
         "solver.method": METHOD, "controller.form": CONTROLLER}
_WORD = st.text(string.ascii_lowercase + "_0123456789", min_size=1, max_size=12)


@st.composite
def invalid_override(draw):
    kind = draw(st.sampled_from(["positive", "nonneg", "name", "key", "coeffs"]))
    if kind == "positive":
        name = draw(st.sampled_from(POSITIVE))
        value = draw(st.floats(max_value=0.0, allow_nan=False) | _NONFINITE)
    elif kind == "nonneg":
        name = draw(st.sampled_from(NONNEG))
        value = draw(st.floats(max_value=-1e-12, allow_nan=False) | _NONFINITE)
    elif kind == "name":
        name = draw(st.sampled_from(sorted(NAMES)))
        value = draw(_WORD.filter(lambda w: w not in NAMES[name]))
    elif kind == "key":
        section = draw(st.sampled_from(sorted({n.split(".")[0] for n in field_names()})))
        key = draw(_WORD.filter(lambda w: f"{section}.{w}" not in field_names()))
        name, value = f"{section}.{key}", 1.0
    else:
        name = "predictor.coeffs"
        n = draw(st.sampled_from([0, MAX_PREDICTOR_ORDER + 1]))
        return {"predictor.name": "general", name: [0.1] * n}, name
    return {name: value}, name


@settings(max_examples=60, deadline=None)
@given(invalid_override())
def test_invalid_values_raise_parameter_error_naming_the_parameter(case):
    overrides, name = case
    try:
        make_params(overrides)
    except ParameterError as exc:
        assert name in str(exc), (overrides, str(exc))
    else:
        raise AssertionError(f"{overrides} accepted")
    # simulate() validates the same way
    try:
        simulate(overrides)
    except ParameterError:
        pass
    else:
        raise AssertionError(f"simulate accepted {overrides}")


def test_rise_and_settling_functions_on_degenerate_input():
    t = np.linspace(0, 1, 11)
    assert math.isnan(rise_time(t, np.zeros(11), 0.0))  # no level to rise to
    assert math.isnan(rise_time(t, -t, -1.0))
    assert settling_time(t, np.ones(11), 1.0) == 0.0


@pytest.mark.parametrize("g", ["abs", "power", "quadratic"])
def test_projection_bound_entry_switches_once_undelayed(g):
    """a_hat rises through a_max = 0.5 near t = 0.5 s (free rate about +0.6 1/s) without a
    measurement delay: the projection's mode switches to the upper bound once and stays
    there, as plain RK4 at a 100x finer step shows. (Found by the property test above: the
    rate of v_o, which the release test reads, was 0 instead of the mass's acceleration
    when v_o is v; the event method then released the estimate at once and located switch
    after switch at the bound, status chattering.)"""
    base = {"friction.model": "coulomb", "predictor.name": "euler", "predictor.N": 1.0,
            "observer.g": g, "observer.k": 2.0, "observer.compensation": False,
            "measurement.delay": 0.0, "controller.form": "ramp", "reference.kind": "ramp",
            "reference.filter": False, "solver.horizon": 3.0, "observer.a_max": 0.5}
    r = simulate({**base, "solver.method": "rk4_events", "solver.step": 1e-3})
    assert r.status == "ok", (r.status, r.t_fail)
    fine = simulate({**base, "solver.method": "rk4", "solver.step": 1e-5})
    a, a_fine = r.data["a_hat"], fine.data["a_hat"]
    assert a.max() == 0.5 and a[-1] == 0.5  # on the bound from its entry to the end
    # plain RK4 is first order where |v_hat| kinks g = abs; 1e-5 s steps: within 2e-3
    assert np.abs(a - a_fine).max() < 2e-3
