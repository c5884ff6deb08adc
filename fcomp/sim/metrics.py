"""Step-response metrics of a run: the numbers of the paper's Tables 2 and 3, and a few more.

A metric convention is a function of the response, not of the simulation (as with
python-control's ``step_info``): :func:`step_metrics` takes the response arrays and the
conventions, so a stored response can be measured again under other conventions without
simulating it again. Conventions (fcomp.model.params.Metrics holds the knobs; defaults in
brackets):

- The response y is the actual position x(t) [``signal = "x"``] or the measured x_o(t).
  Times are measured from the step instant ``reference.start``.
- y_ss, the steady-state value, is the last sample [``final_window = 0``] or the mean over
  the last ``final_window`` seconds.
- The level the fractions refer to, y_ref, is y_ss [``relative_to = "final"``, as in
  MATLAB's stepinfo and python-control's step_info] or the reference amplitude.
- Rise time: from the first crossing of rise_low*y_ref to the first crossing of
  rise_high*y_ref [10 % to 90 %], crossing instants linearly interpolated between samples.
  Missing (NaN) when y never reaches rise_high*y_ref.
- Settling time: the instant after which |y - y_ref| stays within settle_band*|y_ref|
  [2 %], interpolated. Missing when the response has not stayed in the band for at least
  ``settle_hold`` seconds [1 s] before the end of the horizon: with y_ref = y_ss the last
  sample is always inside its own band, so a response still moving at the end would
  otherwise get a made-up settling time.
- Overshoot: 100*(max y - y_ref)/|y_ref| (percent, >= 0); peak: max y and its time.
- IAE: integral of |r(t) - x(t)| over the horizon (trapezoid rule); final_abs_e: |e| at the
  end, e = a_c - a_hat the friction-estimation error.
"""

from __future__ import annotations

import math

import numpy as np

from fcomp.model.params import Metrics, SimParams
from fcomp.model.registry import METRIC_NAMES

#: Axis labels of the metrics, with their units (figures of sweeps, fcomp.report.sweep_plot).
METRIC_LABELS = {
    "rise_time": "rise time [s]",
    "settling_time": "settling time [s]",
    "steady_state": "steady state y_ss [m]",
    "overshoot": "overshoot [%]",
    "peak": "peak [m]",
    "peak_time": "peak time [s]",
    "iae": "IAE, integral of |r - x| [m s]",
    "final_abs_e": "final |e| [m/s²]",
}

#: The log columns a measurement needs: the response x or x_o, r and x for the IAE, e for
#: the final estimation error. fcomp.sweep.store keeps them for every run (its "response").
RESPONSE_COLUMNS = ("t", "r", "x", "x_o", "e")


def _first_crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    """First instant at which y reaches level (upward), linearly interpolated; NaN if never."""
    above = y >= level
    j = int(np.argmax(above))  # the first True (argmax of a boolean array stops there)
    if not above[j]:
        return math.nan
    if j == 0:
        return float(t[0])
    y0, y1 = y[j - 1], y[j]
    return float(t[j - 1] + (level - y0) / (y1 - y0) * (t[j] - t[j - 1]))


def rise_time(t: np.ndarray, y: np.ndarray, y_ref: float, low: float = 0.1,
              high: float = 0.9) -> float:
    """Time from low*y_ref to high*y_ref (first crossings); NaN if high is never reached."""
    if not y_ref > 0:
        return math.nan
    return _first_crossing(t, y, high * y_ref) - _first_crossing(t, y, low * y_ref)


def settling_time(t: np.ndarray, y: np.ndarray, y_ref: float, band: float = 0.02,
                  hold: float = 0.0) -> float:
    """Instant after which |y - y_ref| <= band*|y_ref| for good; NaN if that instant is
    later than ``hold`` seconds before the end (or the end is outside the band)."""
    tol = band * abs(y_ref)
    dev = np.subtract(y, y_ref)
    np.abs(dev, out=dev)  # in place: see step_metrics
    outside = dev > tol
    if not outside.any():
        return float(t[0])
    j = len(y) - 1 - int(np.argmax(outside[::-1]))  # the last sample outside the band
    if j == len(y) - 1:
        return math.nan
    d0, d1 = dev[j], dev[j + 1]  # leaves the outside region between samples j and j+1
    ts = float(t[j] + (d0 - tol) / (d0 - d1) * (t[j + 1] - t[j]))
    return ts if ts <= t[-1] - hold else math.nan


def steady_state(t: np.ndarray, y: np.ndarray, window: float = 0.0) -> float:
    """Last sample, or the mean over the final ``window`` seconds."""
    if window <= 0:
        return float(y[-1])
    return float(np.mean(y[t >= t[-1] - window]))


def step_metrics(t: np.ndarray, y: np.ndarray, r: np.ndarray, x: np.ndarray, e: np.ndarray,
                 conv: Metrics, amplitude: float = 1.0, start: float = 0.0) -> dict[str, float]:
    """All metrics of METRIC_NAMES for one response (see the module docstring); ``t`` is
    increasing, as a log's time column is.

    Written for a log of some 40,000 samples, which a sweep measures once per run: the
    samples from ``start`` on are views, not copies, and no two large temporaries are
    alive at once (each fresh one of a few hundred kB can cost more in page faults than
    the arithmetic, when the allocator has just given the last one back to the system).
    The values are those of the plain formulas, bit for bit (tests/test_metrics.py)."""
    i0 = int(np.searchsorted(t, start, side="left"))  # the first sample with t >= start
    ts, ys = (t[i0:] - start if start else t[i0:]), y[i0:]
    y_ss = steady_state(ts, ys, conv.final_window)
    y_ref = y_ss if conv.relative_to == "final" else amplitude
    sign = 1.0 if y_ref >= 0 else -1.0  # metrics of a negative step on the mirrored response
    yr, ysr = (ys if sign > 0 else -ys), sign * y_ref
    peak_j = int(np.argmax(yr))
    return {
        "rise_time": rise_time(ts, yr, ysr, conv.rise_low, conv.rise_high),
        "settling_time": settling_time(ts, yr, ysr, conv.settle_band, conv.settle_hold),
        "steady_state": y_ss,
        "overshoot": max(0.0, 100.0 * (yr[peak_j] - ysr) / abs(ysr)) if ysr else math.nan,
        "peak": float(ys[peak_j]),
        "peak_time": float(ts[peak_j]),
        "iae": _trapezoid_abs_difference(r, x, t),
        "final_abs_e": float(abs(e[-1])),
    }


def _trapezoid_abs_difference(r: np.ndarray, x: np.ndarray, t: np.ndarray) -> float:
    """The integral of |r - x| over t by the trapezoid rule: ``np.trapezoid(np.abs(r - x),
    t)`` step for step (differences of t times sums of neighbours, halved, added by
    NumPy's pairwise sum), in two buffers instead of five."""
    a = np.subtract(r, x)
    np.abs(a, out=a)
    pairs = np.add(a[1:], a[:-1])
    dt = np.subtract(t[1:], t[:-1], out=a[:-1])  # a is no longer needed
    np.multiply(dt, pairs, out=pairs)
    np.divide(pairs, 2.0, out=pairs)
    return float(np.add.reduce(pairs))


def empty_metrics() -> dict[str, float]:
    """The metrics row of a run that produced no usable response (all NaN)."""
    return {name: math.nan for name in METRIC_NAMES}


def response_metrics(params: SimParams, response: dict[str, np.ndarray],
                     conventions: Metrics | None = None) -> dict[str, float]:
    """Metrics of a run's response (columns RESPONSE_COLUMNS) under ``conventions``
    (default: fcomp.model.params.Metrics())."""
    conv = conventions if conventions is not None else Metrics()
    return step_metrics(response["t"], response[conv.signal], response["r"], response["x"],
                        response["e"], conv, params.reference.amplitude,
                        params.reference.start)


def result_metrics(result, conventions: Metrics | None = None) -> dict[str, float]:
    """Metrics of a :class:`fcomp.sim.simulate.SimResult` (all NaN unless it ended ok), under
    ``conventions``; by default fcomp.model.params.Metrics(): the response x, rise time from 10 %
    to 90 %, settling band 2 % held at least 1 s before the end, both relative to the
    final value (the last sample). The paper's Tables 2 and 3 use a 1 % band: their
    configs set metrics.settle_band = 0.01, and fcomp.experiment.config.single returns a cell's
    conventions with its parameters (``params, conventions = single("table3", ...)``)."""
    if result.status != "ok":
        return empty_metrics()
    return response_metrics(result.params, result.data, conventions)
