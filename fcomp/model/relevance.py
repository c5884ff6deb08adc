"""Which parameters act on a run: the rule that leaves the others null in its metrics row.

Every run carries every parameter (its identity, fcomp.model.params.run_hash, hashes them all),
but many have no effect on it: the Stribeck velocity under Coulomb friction, the
predictor of a run without compensation. In a row, such a parameter is missing (null in
Parquet, NaN or None in pandas), so that ``df.groupby("predictor.name")`` counts the runs
in which the predictor acted. A parameter acts on a run when changing it can change the
motion of the mass or the control force (x, v, u of Figure 1):

- friction: the parameters the model's declaration lists as used (``uses`` of its module
  in fcomp/model/friction/; ``lugre``, say, reads Fc, Fs, Fv, v_s, sigma0 and sigma1, eqs.
  68-70, and ``none`` reads nothing), and with any of them Fc's drift (fc_ramp, fc_step,
  and fc_step_time when fc_step is not 0); ``rest_velocity`` (the stiction reading) only
  under a method that locates events (``rk4_events``; its declaration's
  ``locates_events``, fcomp/model/method/) with a model that can stick (its declaration's
  ``static``);
- observer and predictor: only with ``observer.compensation`` on (without it the estimate
  never reaches u); then ``observer.alpha`` only with g = lncosh, ``observer.mu`` only with
  g = power, ``observer.sign_eps`` only with a sign other than sgn, ``predictor.N`` only
  for the predictors built on L(s) (not ``exact`` or ``none``), ``predictor.coeffs`` only
  for ``general``;
- reference: ``period`` for square and triangle waves, ``frequency`` for the sine,
  ``start`` for the step and the ramp, ``w_pc`` when the reference filter is on;
- measurement: ``seed`` only with noise, ``interp`` only with a delay (true or assumed)
  and a fixed-step method (a method that locates events, ``rk4_events``, reads its delay
  line by its own interpolation);
- ``observer.bound_on`` only with a bound (``observer.a_max``).

Without compensation the observer still runs as a monitor: the logged a_hat, e, v_hat and
e_v and the metric ``final_abs_e`` depend on its parameters although the row shows them
as missing (they are the config's values, in the run's parameters and its stored config).
"""

from __future__ import annotations

from typing import Any

from fcomp.model import variants
from fcomp.model.friction import MODELS as FRICTION_MODELS, resolve as resolve_friction
from fcomp.model.method import BY_NAME as METHOD_BY_NAME
from fcomp.model.params import SimParams, flatten
from fcomp.model.variants import uses

#: The friction parameters each friction model uses (besides Fc's drift, which every
#: model with a Coulomb level uses), from its declaration (fcomp.model.friction).
FRICTION_USES = uses(FRICTION_MODELS)

#: The parameters each observer function g, sign, predictor and reference reads, from
#: their declarations (fcomp.model.variants); a parameter of those sections that the
#: run's choice does not read does not act.
G_USES = uses(variants.G_FUNCTIONS)
SIGN_USES = uses(variants.SIGNS)
PREDICTOR_USES = uses(variants.PREDICTORS)
REFERENCE_USES = uses(variants.REFERENCES)


def _read_by_some(table: dict[str, tuple[str, ...]]) -> set[str]:
    """The parameters that at least one choice of ``table`` reads."""
    return {name for used in table.values() for name in used}


#: The observer, predictor and reference parameters that some choice reads.
OBSERVER_CHOICE_PARAMS = _read_by_some(G_USES) | _read_by_some(SIGN_USES)
PREDICTOR_CHOICE_PARAMS = _read_by_some(PREDICTOR_USES)
REFERENCE_CHOICE_PARAMS = _read_by_some(REFERENCE_USES)


def unused(p: SimParams) -> set[str]:
    """The dotted names of the parameters that do not act on a run with parameters ``p``."""
    out: set[str] = set()
    fr = p.friction
    model = resolve_friction(fr.model)  # a built-in, or a module of one's own
    used = set(model.uses)
    if used:
        used |= {"fc_ramp", "fc_step"} | ({"fc_step_time"} if fr.fc_step != 0 else set())
    out |= {f"friction.{n}" for n, _ in fr
            if n not in ("model", "rest_velocity") and n not in used}
    if not p.observer.compensation:
        out |= {f"observer.{n}" for n, _ in p.observer if n != "compensation"}
        out |= {f"predictor.{n}" for n, _ in p.predictor}
    else:
        read = set(G_USES[p.observer.g]) | set(SIGN_USES[p.observer.sign])
        out |= {f"observer.{n}" for n in OBSERVER_CHOICE_PARAMS if n not in read}
        read = set(PREDICTOR_USES[p.predictor.name])
        out |= {f"predictor.{n}" for n in PREDICTOR_CHOICE_PARAMS if n not in read}
    read = set(REFERENCE_USES[p.reference.kind])
    out |= {f"reference.{n}" for n in REFERENCE_CHOICE_PARAMS if n not in read}
    if not p.reference.filter:
        out.add("reference.w_pc")
    m = p.measurement
    if m.noise_x == 0 and m.noise_v == 0:
        out.add("measurement.seed")
    events = METHOD_BY_NAME[p.solver.method].locates_events
    if (m.delay == 0 and p.assumed_delay == 0) or events:
        out.add("measurement.interp")
    if p.observer.a_max is None:
        out.add("observer.bound_on")
    if not (events and model.static is not None):
        out.add("friction.rest_velocity")
    return out


def acting(p: SimParams) -> dict[str, Any]:
    """The dotted view of every parameter (fcomp.model.params.flatten), with None for those that
    do not act on the run (:func:`unused`)."""
    skip = unused(p)
    return {k: (None if k in skip else v) for k, v in flatten(p).items()}
