"""The conditioning check of a sweep (``fcomp sweep --check-conditioning``): has a metric one
value, or does a perturbation that no experiment could resolve move it?

Converging in the solver's step (fcomp.experiment.stepcheck) is not the same as having one answer.
Where the mass is stuck or creeps, the compensation u_c + M a_hat sgn(v_hat) switches on
the sign of a v_hat that may be 1e-12 m/s or less, a decaying filter transient: the
exact-arithmetic answer is deterministic, but rounding, another order of additions or any
sensor noise decides it. Each run is run again under :data:`PERTURBATIONS`, each a run of
its own (its own hash and file in runs/: resumed, parallel and reused like any run):

- the half step (the run of ``--check-step``);
- white noise on the measured velocity v_o of 1e-12, 1e-9 and 1e-6 m/s (standard
  deviation, one draw per grid step, seeds 1 and 2; not on a run with measurement noise of
  its own, whose noise another seed would redraw), and an offset of v_o of +-1e-9 m/s:
  far below any velocity sensor's resolution (an encoder of 1e-6 m read at 1 kHz resolves
  1e-3 m/s). The offset decides sgn(v_o) where v_o would be exactly 0, the noise makes it
  flip at random there;
- the stiction reading toggled: ``friction.rest_velocity`` at :data:`REST_READING` when it
  is off, off when it is on (only where it acts: rk4_events with a model that sticks).

metrics.parquet then holds, per metric, ``{metric}_low`` and ``{metric}_high`` (the least
and largest value over the run and its perturbed runs) and ``{metric}_spread`` (high - low:
NaN where the metric is missing in all, +inf where it is missing or the run fails in some
only), ``conditioned`` (every perturbed run ends ok and every metric of :data:`TOLERANCE`
spreads by at most its tolerance; null where the run is not checked or does not end ok
itself), ``conditioning_cause`` (the perturbations
that move a metric by more than its tolerance) and ``conditioning_hashes`` (the perturbed
runs, so that ``fcomp clean`` keeps their files).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

from fcomp.model.params import SimParams, flatten, make_params, run_hash
from fcomp.model.registry import METRIC_NAMES
from fcomp.model.relevance import unused
from fcomp.experiment.stepcheck import STEP_TOLERANCE

if TYPE_CHECKING:
    import pandas as pd

    from fcomp.experiment.config import Run

#: Largest spread under which a metric counts as having one value: the step check's
#: tolerance (0.01 s on times, 0.001 on the steady state).
TOLERANCE = STEP_TOLERANCE
#: The stiction reading the check switches on where it is off [m/s] (the value that
#: rk4_events used by default before it became an option).
REST_READING = 1e-9
#: Standard deviations of the measured-velocity perturbations [m/s], and their seeds.
NOISE_LEVELS = (1e-12, 1e-9, 1e-6)
NOISE_SEEDS = (1, 2)
#: The offsets of the measured velocity [m/s].
BIASES = (1e-9, -1e-9)

#: Column suffixes and columns of metrics.parquet.
LOW, HIGH, SPREAD = "_low", "_high", "_spread"
CONDITIONED = "conditioned"
CAUSE = "conditioning_cause"
CHECK_HASHES = "conditioning_hashes"
#: The label that names a perturbed run's perturbation (progress lines only).
CHECK_LABEL = "check"


@dataclasses.dataclass(frozen=True)
class Perturbation:
    """A named change of a run's parameters: ``change(p)`` gives the dotted overrides, or
    None where the perturbation does not act on the run."""

    name: str
    change: Callable[[SimParams], dict[str, Any] | None]


def _half_step(p: SimParams) -> dict[str, Any]:
    return {"solver.step": p.solver.step / 2}


def _velocity_noise(level: float, seed: int) -> Callable[[SimParams], dict[str, Any] | None]:
    def change(p: SimParams) -> dict[str, Any] | None:
        # a run with noise of its own is left out: x_o's and v_o's noise come from one seeded
        # stream, so another seed would draw a new realisation of the run's own noise, a
        # perturbation as large as that noise and not one of `level`
        if p.measurement.noise_x > 0 or p.measurement.noise_v > 0:
            return None
        return {"measurement.noise_v": level, "measurement.seed": p.measurement.seed + seed}
    return change


def _velocity_bias(bias: float) -> Callable[[SimParams], dict[str, Any]]:
    def change(p: SimParams) -> dict[str, Any]:
        return {"measurement.bias_v": p.measurement.bias_v + bias}
    return change


def _stiction_toggled(p: SimParams) -> dict[str, Any] | None:
    if "friction.rest_velocity" in unused(p):
        return None
    return {"friction.rest_velocity": REST_READING if p.friction.rest_velocity == 0 else 0.0}


#: The name of the half-step perturbation (its rows also give the step differences).
HALF_STEP = "half step"
#: The perturbations of the check, in the order of its columns and progress lines.
PERTURBATIONS: tuple[Perturbation, ...] = (
    Perturbation(HALF_STEP, _half_step),
    *(Perturbation(f"v_o noise {level:g} m/s, seed {seed}", _velocity_noise(level, seed))
      for level in NOISE_LEVELS for seed in NOISE_SEEDS),
    *(Perturbation(f"v_o offset {bias:+g} m/s", _velocity_bias(bias)) for bias in BIASES),
    Perturbation("stiction reading toggled", _stiction_toggled),
)


def perturbed(run: "Run", which: Sequence[Perturbation] = PERTURBATIONS) -> list["Run"]:
    """The perturbed runs of ``run`` under ``which`` (default: all) that act on it, each
    labelled with its perturbation (:data:`CHECK_LABEL`); a ParameterError naming the run
    where one is refused (a half step of too many steps)."""
    flat = flatten(run.params)
    labels = ", ".join(f"{k}={v}" for k, v in run.labels.items())
    out = []
    for pert in which:
        change = pert.change(run.params)
        if change is None:
            continue
        params = make_params(flat | change, source=f"run [{labels}] with {pert.name}")
        out.append(dataclasses.replace(run, params=params, run_hash=run_hash(params),
                                       labels={**run.labels, CHECK_LABEL: pert.name}))
    return out


def spread(values: Sequence[float]) -> tuple[float, float, float]:
    """(low, high, high - low) of a metric over a run and its perturbed runs: NaN where it
    is missing in all, a spread of +inf where it is missing in some only."""
    present = [v for v in values if not math.isnan(v)]
    if not present:
        return math.nan, math.nan, math.nan
    low, high = min(present), max(present)
    return low, high, (high - low) if len(present) == len(values) else math.inf


def moves(metric: str, width: float) -> bool:
    """Whether a spread marks its cell (NaN: not checked, or missing everywhere)."""
    return not math.isnan(width) and width > TOLERANCE.get(metric, 0.0)


def with_spreads(df: "pd.DataFrame",
                 checked: Mapping[str, Sequence[tuple[str, Mapping[str, Any]]]]) -> "pd.DataFrame":
    """``df`` (metrics rows, one per run) with the check's columns (module docstring), from
    ``checked`` (run_hash of a row -> (perturbation, stored row) of each of its perturbed
    runs); the rows of runs not checked, or not ok themselves, get nulls. ``df`` unchanged
    when ``checked`` is empty."""
    if not checked:
        return df
    cols: dict[str, list[Any]] = {name + sfx: [] for name in METRIC_NAMES
                                  for sfx in (LOW, HIGH, SPREAD)}
    cols |= {CONDITIONED: [], CAUSE: [], CHECK_HASHES: []}
    for row in df.to_dict("records"):
        others = checked.get(row["run_hash"])
        cols[CHECK_HASHES].append(None if others is None
                                  else " ".join(r["run_hash"] for _, r in others))
        if others is None or row["status"] != "ok":
            for name in METRIC_NAMES:
                for sfx in (LOW, HIGH, SPREAD):
                    cols[name + sfx].append(math.nan)
            cols[CONDITIONED].append(None)
            cols[CAUSE].append(None)
            continue
        causes = []
        conditioned = all(r["status"] == "ok" for _, r in others)
        for pert, other in others:
            failed = other["status"] != "ok"
            if failed or any(moves(m, spread([float(row[m]), float(other[m])])[2])
                             for m in TOLERANCE):
                causes.append(f"{pert} ({other['status']})" if failed else pert)
        ends: list[str] = []  # the perturbations at the ends of a spread that moves
        for name in METRIC_NAMES:
            values = [float(row[name])] + [math.nan if r["status"] != "ok" else float(r[name])
                                           for _, r in others]
            low, high, width = spread(values)
            cols[name + LOW].append(low)
            cols[name + HIGH].append(high)
            cols[name + SPREAD].append(width)
            if name in TOLERANCE and moves(name, width):
                conditioned = False
                ends += [pert for (pert, _), v in zip(others, values[1:]) if v in (low, high)]
        if not causes and ends:
            # none moves the run by itself beyond the tolerance, two of them apart do
            causes = [f"{pert} (with the others at the ends of the range)"
                      for pert in dict.fromkeys(ends)]
        cols[CONDITIONED].append(conditioned)
        cols[CAUSE].append("; ".join(causes) or None)
    out = df.assign(**cols)
    out[CONDITIONED] = out[CONDITIONED].astype("boolean")
    return out


__all__ = ["PERTURBATIONS", "HALF_STEP", "Perturbation", "TOLERANCE", "REST_READING", "NOISE_LEVELS",
           "NOISE_SEEDS", "BIASES", "LOW", "HIGH", "SPREAD", "CONDITIONED", "CAUSE", "CHECK_HASHES",
           "CHECK_LABEL", "perturbed", "spread", "moves", "with_spreads"]
