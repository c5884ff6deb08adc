"""The registries are the only source of model names (fcomp.model.registry): the parameter types
accept exactly their keys, the codes are what the kernel branches on, and every registered
name runs through the kernel."""

from __future__ import annotations

import typing
from pathlib import Path

import pytest

from fcomp import ParameterError, make_params, simulate
from fcomp.model.friction import BY_NAME as FRICTION_BY_NAME
from fcomp.model.params import SimParams
from fcomp.model.registry import CHOICES

ROOT = Path(__file__).resolve().parents[1]


def _literal_values(dotted: str) -> tuple:
    section, name = dotted.split(".")
    model = SimParams.model_fields[section].annotation
    annotation = model.model_fields[name].annotation
    if typing.get_origin(annotation) is not typing.Literal:  # friction.model: a name or a path
        annotation = next(a for a in typing.get_args(annotation)
                          if typing.get_origin(a) is typing.Literal)
    return typing.get_args(annotation)


@pytest.mark.parametrize("dotted", list(CHOICES))
def test_parameter_type_accepts_exactly_the_registry_keys(dotted):
    assert _literal_values(dotted) == tuple(CHOICES[dotted])
    with pytest.raises(ParameterError, match=dotted.replace(".", r"\.")):
        make_params({dotted: "no_such_name"})


@pytest.mark.parametrize("dotted", list(CHOICES))
def test_codes_are_distinct_and_contiguous(dotted):
    assert sorted(CHOICES[dotted].values()) == list(range(len(CHOICES[dotted])))


SMOKE = [(dotted, name) for dotted, reg in CHOICES.items() for name in reg]


@pytest.mark.parametrize("dotted, name", SMOKE, ids=[f"{d}={n}" for d, n in SMOKE])
def test_every_registered_name_runs(dotted, name):
    over = {dotted: name, "solver.horizon": 0.3, "solver.step": 1e-4}
    if dotted == "friction.model" and FRICTION_BY_NAME[name].bristle:
        over["solver.method"] = "rk4_lugre_exp"  # Dahl's undamped bristles: stiff for RK4
    if (dotted, name) == ("predictor.name", "general"):
        over["predictor.coeffs"] = [0.05]
    r = simulate(over)
    assert r.status == "ok" and len(r.t) == 301


def test_the_docs_name_every_registered_choice():
    """docs/configs.md's row of each model choice names every registered name of it."""
    rows = (ROOT / "docs" / "configs.md").read_text().splitlines()
    for dotted, registry in CHOICES.items():
        row = next(line for line in rows if line.startswith(f"| `{dotted}`"))
        missing = [name for name in registry if f"`{name}`" not in row.split("|", 3)[3]]
        assert missing == [], (dotted, missing)


def test_the_declarations_give_the_registries():
    """Every registry covers one declaration table (fcomp.model.variants,
    fcomp.model.friction) name for name, its codes are 0..n-1 with none twice (two
    names on one code would share a compiled branch; a gap is a code no kernel branch
    serves), and each declaration's parameters are fields of its section of SimParams (a
    misspelt name would make relevance mark a parameter unused that the model reads)."""
    from fcomp.model import friction as friction_models, variants

    declared = {"friction.model": friction_models.MODELS, "observer.g": variants.G_FUNCTIONS,
                "observer.sign": variants.SIGNS, "predictor.name": variants.PREDICTORS,
                "reference.kind": variants.REFERENCES,
                "controller.form": variants.CONTROLLER_FORMS,
                "solver.method": variants.METHODS,
                "measurement.interp": variants.DELAY_INTERPS}
    assert set(declared) == set(CHOICES)
    for dotted, decls in declared.items():
        assert set(CHOICES[dotted]) == {d.name for d in decls}, dotted
        codes = sorted(CHOICES[dotted].values())
        assert codes == list(range(len(decls))), (dotted, codes)
    for section, decls in (("friction", friction_models.MODELS),
                           ("predictor", variants.PREDICTORS)):
        fields = set(SimParams.model_fields[section].annotation.model_fields)
        for d in decls:
            assert set(d.uses) <= fields, (section, d.name, set(d.uses) - fields)
