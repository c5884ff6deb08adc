"""The rule of fcomp.model.relevance checked against the simulation itself: a parameter said not
to act on a run leaves the mass's motion and the control force bit for bit unchanged when
it changes, and the parameters said to act do change them."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from fcomp import simulate
from fcomp.errors import ParameterError
from fcomp.model.friction import BY_NAME as FRICTION_BY_NAME
from fcomp.model.params import flatten, make_params
from fcomp.model.registry import CHOICES
from fcomp.model.relevance import FRICTION_USES, acting, unused

SHORT = {"solver.step": 1e-3, "solver.horizon": 1.5, "controller.Kp": 4.0,
         "controller.Kv": 20.0}
MOTION = ("x", "v", "u")

#: Runs that between them leave every kind of parameter unused somewhere.
#: the models with a bristle state (LuGre, Dahl) are stiff under plain RK4
LUGRE = {"solver.method": "rk4_lugre_exp", "solver.step": 5e-4}

SETTINGS = [
    {"friction.model": m, **(LUGRE if FRICTION_BY_NAME[m].bristle else {})}
    for m in FRICTION_USES
] + [
    {"observer.compensation": False},
    {"predictor.name": "exact", "observer.g": "power"},
    {"predictor.name": "none", "reference.kind": "sine", "reference.filter": False},
    {"reference.kind": "square", "reference.period": 1.0},
    {"measurement.delay": 0.0},
]


def _other(name: str, value: Any) -> Any:
    """A different valid value of a parameter."""
    if name in CHOICES:
        return next(c for c in CHOICES[name] if c != value)
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 7
    if isinstance(value, float):
        return value * 1.5 + 0.05
    if value is None:
        return 0.5
    return None


def _motion(overrides: dict[str, Any]) -> np.ndarray:
    r = simulate({**SHORT, **overrides})
    assert r.status == "ok", overrides
    return np.stack([r[c] for c in MOTION])


@pytest.mark.parametrize("setting", SETTINGS, ids=lambda s: ",".join(f"{k}={v}" for k, v in s.items()))
def test_a_parameter_that_does_not_act_changes_nothing(setting):
    p = make_params({**SHORT, **setting})
    base = _motion(setting)
    flat = flatten(p)
    checked = 0
    for name in sorted(unused(p)):
        value = _other(name, flat[name])
        if value is None:
            continue
        try:
            make_params({**SHORT, **setting, name: value})
        except ParameterError:  # coefficients of a named predictor, say: not a valid run
            continue
        changed = _motion({**setting, name: value})
        assert np.array_equal(changed, base), f"{name} acts on {setting}"
        checked += 1
    assert checked >= 3


@pytest.mark.parametrize("model", [m for m in FRICTION_USES if m != "none"])
def test_the_friction_parameters_a_model_uses_do_act(model):
    setting = {"friction.model": model, "friction.stick_band": 0.05,
               **(LUGRE if FRICTION_BY_NAME[model].bristle else {})}
    base = _motion(setting)
    for name in FRICTION_USES[model]:
        field = f"friction.{name}"
        value = _other(field, flatten(make_params({**SHORT, **setting}))[field])
        assert not np.array_equal(_motion({**setting, field: value}), base), field


def test_acting_is_flatten_with_the_unused_set_to_none():
    p = make_params({"observer.compensation": False, "friction.model": "coulomb"})
    view = acting(p)
    assert view["predictor.name"] is None and view["observer.k"] is None
    assert view["friction.Fc"] == 4.0 and view["friction.v_s"] is None
    assert set(view) == set(flatten(p))


@pytest.mark.parametrize("model", list(FRICTION_USES))
def test_the_stiction_reading_acts_only_under_rk4_events_on_a_model_that_sticks(model):
    """friction.rest_velocity is read by rk4_events' stuck mode alone: it changes the motion
    of a model whose declaration has a static level, and nothing of any other."""
    setting = {"friction.model": model, "solver.method": "rk4_events",
               "friction.stick_band": 0.05}
    sticks = FRICTION_BY_NAME[model].static is not None
    assert ("friction.rest_velocity" in unused(make_params({**SHORT, **setting}))) != sticks
    same = np.array_equal(_motion(setting), _motion({**setting, "friction.rest_velocity": 0.2}))
    assert same != sticks, model
