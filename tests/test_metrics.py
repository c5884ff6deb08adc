"""fcomp's step-response metrics against python-control's step_info and closed forms.

python-control takes sample instants (the first sample at or past a level, the sample after
the last one outside the band); fcomp interpolates linearly between samples. The two must
therefore agree within one sample interval dt, and fcomp must be exact (up to the
interpolation error, O(dt^2)) on responses whose crossings are known analytically.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy import signal

from fcomp import make_params, simulate
from fcomp.model.params import make_metrics
from fcomp.sim.metrics import result_metrics, rise_time, settling_time, step_metrics
from fcomp.model.params import Metrics

DEFAULT = Metrics()  # 10-90 % rise, 2 % band, relative to the final value, last sample


def _fcomp(t, y, conv=DEFAULT, amplitude=1.0):
    return step_metrics(t, y, np.ones_like(t) * amplitude, y, np.zeros_like(t), conv,
                        amplitude=amplitude, start=0.0)


def _compare_with_control(t, y, m, dt):
    info = control.step_info(y, T=t)  # defaults: 10-90 %, 2 %, yfinal = last sample
    assert m["steady_state"] == pytest.approx(info["SteadyStateValue"], abs=1e-12)
    assert abs(m["rise_time"] - info["RiseTime"]) <= dt + 1e-12
    assert abs(m["settling_time"] - info["SettlingTime"]) <= dt + 1e-12
    assert m["peak"] == pytest.approx(info["Peak"], abs=1e-12)
    assert m["peak_time"] == pytest.approx(info["PeakTime"], abs=1e-12)
    assert m["overshoot"] == pytest.approx(info["Overshoot"], abs=1e-9)


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.8, 1.5])
def test_second_order_step_matches_control_step_info_and_closed_forms(zeta):
    wn, dt = 4.0, 1e-3
    t = np.arange(0.0, 25.0 + dt / 2, dt)  # envelope exp(-zeta wn t) < 1e-8 at the end
    _, y = signal.step(signal.lti([wn**2], [1.0, 2 * zeta * wn, wn**2]), T=t)
    m = _fcomp(t, y)
    _compare_with_control(t, y, m, dt)
    if zeta < 1:  # textbook overshoot and peak time of an underdamped 2nd-order system
        wd = wn * math.sqrt(1 - zeta**2)
        assert m["overshoot"] == pytest.approx(
            100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), abs=1e-3)
        assert abs(m["peak_time"] - math.pi / wd) <= dt
    else:
        assert m["overshoot"] == 0.0


def test_no_friction_closed_loop_matches_control_step_info():
    """The linear 'No friction exists' run (eq. 63 with H_p), on x and on x_o."""
    p = {"friction.model": "none", "observer.compensation": False,
         "measurement.delay": 0.2, "solver.horizon": 6.0, "solver.step": 1e-3}
    r = simulate(p)
    for sig in ("x", "x_o"):
        m = result_metrics(r, make_metrics({"signal": sig}))
        _compare_with_control(r.t, r[sig], m, 1e-3)
    # the measured response is the actual one shifted by T_d: same rise time, settling
    # time later by exactly T_d
    mx = result_metrics(r, make_metrics({"metrics.signal": "x"}))
    mo = result_metrics(r, make_metrics({"metrics.signal": "x_o"}))
    # (tolerance: the two final samples, x(6) and x(5.8), differ by ~1e-7 and the levels are
    # fractions of the final sample)
    assert mo["rise_time"] == pytest.approx(mx["rise_time"], abs=1e-6)
    assert mo["settling_time"] == pytest.approx(mx["settling_time"] + 0.2, abs=1e-6)


def test_no_friction_closed_loop_against_control_on_the_transfer_function():
    """step_info on eq. (63) x H_p(s) as a control.TransferFunction (its own simulation)."""
    r = simulate({"friction.model": "none", "observer.compensation": False,
                  "measurement.delay": 0.0, "solver.horizon": 8.0})
    m = result_metrics(r)
    s = control.tf("s")
    T = 5 * 15 * 3 / ((s + 5) * (s + 15) * (s + 3))
    info = control.step_info(T, T=np.linspace(0, 8, 80001))
    assert m["rise_time"] == pytest.approx(info["RiseTime"], abs=2e-4)
    assert m["settling_time"] == pytest.approx(info["SettlingTime"], abs=2e-4)
    assert m["steady_state"] == pytest.approx(1.0, abs=1e-6)


def test_first_order_analytic_rise_and_settling():
    tau, dt = 0.7, 1e-3
    t = np.arange(0.0, 25 * tau, dt)
    y = 1.0 - np.exp(-t / tau)
    m = _fcomp(t, y)
    assert m["rise_time"] == pytest.approx(tau * math.log(9.0), abs=1e-6)  # ln(0.9/0.1)
    assert m["settling_time"] == pytest.approx(tau * math.log(50.0), abs=1e-6)  # 2 % band
    assert m["steady_state"] == pytest.approx(1.0, abs=1e-10)
    assert m["overshoot"] == 0.0
    # the same with the plain functions and the exact reference level
    assert rise_time(t, y, 1.0) == pytest.approx(tau * math.log(9.0), abs=1e-6)
    assert rise_time(t, y, 1.0, 0.05, 0.95) == pytest.approx(tau * math.log(19.0), abs=1e-6)
    assert settling_time(t, y, 1.0, 0.05) == pytest.approx(tau * math.log(20.0), abs=1e-6)


def test_negative_step_gives_mirrored_metrics():
    tau = 0.5
    t = np.arange(0.0, 15.0, 1e-3)
    y = 1.0 - np.exp(-t / tau)
    up, down = _fcomp(t, 2 * y, amplitude=2.0), _fcomp(t, -2 * y, amplitude=-2.0)
    assert down["rise_time"] == pytest.approx(up["rise_time"], abs=1e-12)
    assert down["settling_time"] == pytest.approx(up["settling_time"], abs=1e-12)
    assert down["steady_state"] == pytest.approx(-up["steady_state"], abs=1e-12)


def test_never_settling_gives_nan_settling_time():
    t = np.arange(0.0, 20.0, 1e-3)
    y = 1.0 - np.exp(-t) + 0.1 * np.sin(3 * t)  # keeps oscillating +-10 %
    assert np.abs(y[-1] - 1.0) > 0.02
    assert math.isnan(settling_time(t, y, 1.0))
    conv = Metrics(relative_to="reference")
    m = _fcomp(t, y, conv)
    assert math.isnan(m["settling_time"])
    assert not math.isnan(m["rise_time"])
    # a mean over a final window as the steady state: the last sample is 3 % off it
    conv_w = Metrics(final_window=2 * math.pi / 3 * 2)
    assert math.isnan(_fcomp(t, y, conv_w)["settling_time"])


def test_never_reaching_90_percent_gives_nan_rise_time():
    t = np.arange(0.0, 10.0, 1e-3)
    y = 0.85 * (1.0 - np.exp(-2 * t))
    assert math.isnan(rise_time(t, y, 1.0))
    m = _fcomp(t, y, Metrics(relative_to="reference"))
    assert math.isnan(m["rise_time"])
    assert math.isnan(m["settling_time"])  # 15 % away from the reference at the end


def test_already_settled_response_settles_at_time_zero():
    t = np.arange(0.0, 2.0, 1e-3)
    y = np.ones_like(t)
    assert settling_time(t, y, 1.0) == 0.0


def test_metrics_measured_from_the_step_instant():
    """A step at t0 gives the same metrics as the same response starting at 0."""
    h = 1e-3
    p = {"friction.model": "none", "observer.compensation": False, "solver.horizon": 6.0,
         "solver.step": h}
    m0 = result_metrics(simulate(p))
    m1 = result_metrics(simulate({**p, "reference.start": 0.5, "solver.horizon": 6.5}))
    for key in ("rise_time", "settling_time", "steady_state", "overshoot", "peak_time"):
        assert m1[key] == pytest.approx(m0[key], abs=h), key


def test_delayed_step_is_an_exact_time_shift():
    """The step is held over the RK4 stages (as Simulink's Step block in a fixed-step run),
    so a step at t_s > 0 acts exactly at t_s."""
    h = 1e-3
    p = {"friction.model": "none", "observer.compensation": False, "solver.horizon": 3.0,
         "solver.step": h}
    a = simulate(p)
    b = simulate({**p, "reference.start": 0.5, "solver.horizon": 3.5})
    n = int(round(0.5 / h))
    # the loop is time invariant and starts at rest: x_b(t + 0.5) = x_a(t) (rounding only)
    assert np.max(np.abs(b["x"][n:] - a["x"])) < 1e-9


def test_diverged_run_has_all_nan_metrics():
    r = simulate({"friction.model": "none", "observer.compensation": False,
                  "solver.horizon": 1.0, "solver.bound": 0.5, "reference.amplitude": 2.0})
    assert r.status == "diverged"
    assert all(math.isnan(v) for v in result_metrics(r).values())


def test_params_metric_defaults_are_the_documented_convention():
    m = make_metrics()
    assert result_metrics(simulate({"solver.horizon": 3.0})) == result_metrics(
        simulate({"solver.horizon": 3.0}), m)  # the default of result_metrics
    assert (m.signal, m.rise_low, m.rise_high, m.settle_band, m.relative_to,
            m.final_window) == ("x", 0.1, 0.9, 0.02, "final", 0.0)


def _plain_metrics(t, y, r, x, e, conv, amplitude, start):
    """The module docstring's definitions written plainly (masks, index lists, a fresh
    array per step, np.trapezoid), the oracle of step_metrics' buffer-saving code."""
    keep = t >= start
    ts, ys = t[keep] - start, y[keep]
    y_ss = float(ys[-1]) if conv.final_window <= 0 else float(
        np.mean(ys[ts >= ts[-1] - conv.final_window]))
    y_ref = y_ss if conv.relative_to == "final" else amplitude
    sign = 1.0 if y_ref >= 0 else -1.0
    yr, ysr = sign * ys, sign * y_ref

    def crossing(level):
        above = np.flatnonzero(yr >= level)
        if above.size == 0:
            return math.nan
        j = int(above[0])
        if j == 0:
            return float(ts[0])
        return float(ts[j - 1] + (level - yr[j - 1]) / (yr[j] - yr[j - 1]) * (ts[j] - ts[j - 1]))

    rise = (crossing(conv.rise_high * ysr) - crossing(conv.rise_low * ysr)) if ysr > 0 else math.nan
    tol = conv.settle_band * abs(ysr)
    dev = np.abs(yr - ysr)
    outside = np.flatnonzero(dev > tol)
    if outside.size == 0:
        settle = float(ts[0])
    elif outside[-1] == len(yr) - 1:
        settle = math.nan
    else:
        j = int(outside[-1])
        settle = float(ts[j] + (dev[j] - tol) / (dev[j] - dev[j + 1]) * (ts[j + 1] - ts[j]))
        settle = settle if settle <= ts[-1] - conv.settle_hold else math.nan
    peak_j = int(np.argmax(yr))
    return {"rise_time": rise, "settling_time": settle, "steady_state": y_ss,
            "overshoot": max(0.0, 100.0 * (yr[peak_j] - ysr) / abs(ysr)) if ysr else math.nan,
            "peak": float(ys[peak_j]), "peak_time": float(ts[peak_j]),
            "iae": float(np.trapezoid(np.abs(r - x), t)), "final_abs_e": float(abs(e[-1]))}


@pytest.mark.parametrize("amplitude, start", [(1.0, 0.0), (-1.0, 0.0), (2.0, 0.75)])
@pytest.mark.parametrize("conv", [
    Metrics(settle_band=0.01),
    Metrics(relative_to="reference", final_window=1.0, signal="x_o"),
    Metrics(rise_low=0.05, rise_high=0.95, settle_hold=0.0),
])
def test_step_metrics_equal_the_plain_formulas_bit_for_bit(conv, amplitude, start):
    """step_metrics works in views and reused buffers; its values must be exactly those of
    the definitions (on a closed-loop LuGre run with delay), not merely close to them."""
    p = {"friction.model": "lugre", "measurement.delay": 0.2, "solver.horizon": 8.0,
         "solver.step": 1e-4, "solver.method": "rk4_lugre_exp",
         "reference.amplitude": amplitude, "reference.start": start}
    res = simulate(make_params(p))
    assert res.status == "ok"
    d = res.data
    args = (d["t"], d[conv.signal], d["r"], d["x"], d["e"], conv, amplitude, start)
    got, want = step_metrics(*args), _plain_metrics(*args)
    assert got.keys() == want.keys()
    for k in want:
        assert got[k] == want[k] or (math.isnan(got[k]) and math.isnan(want[k])), k
    assert not math.isnan(got["rise_time"])  # compared as numbers, not NaN with NaN
    if conv.relative_to != "reference":  # x_o against r keeps the friction's offset
        assert not math.isnan(got["settling_time"])
