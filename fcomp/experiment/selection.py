"""Subsets and summaries of an experiment's runs: the ``--only`` selection of a sweep, and
the parameters that vary between its runs (for ``fcomp sweep --dry-run``)."""

from __future__ import annotations

import dataclasses
from typing import Any

from fcomp.experiment.config import Experiment, Run
from fcomp.errors import ParameterError, nearest
from fcomp.model.params import field_names, flatten
from fcomp.model.relevance import acting
from fcomp.experiment.layout import CASE


def _value(run: Run, key: str) -> Any:
    """A run's axis value, or its parameter, named by key (``case``, an axis, a parameter)."""
    if key in run.labels:
        return run.labels[key]
    if key == CASE:
        return None
    if key.startswith("metrics."):
        return flatten(run.metrics)[key]
    return flatten(run.params)[key]


def shown_value(value: Any) -> str:
    """A value as --only takes it and its messages show it: floats in %g."""
    return f"{value:g}" if isinstance(value, float) else str(value)


def select(exp: Experiment, only: dict[str, list[Any]], option: str = "--only") -> Experiment:
    """The experiment with only the runs that take, for every key of ``only`` (``case``, an
    axis or any parameter), one of its values; a key that no run takes a value of is a
    ParameterError that lists the values there are."""
    if not only:
        return exp
    valid = [CASE, *field_names()]
    for key, values in only.items():
        if key not in valid:
            raise ParameterError(f"{option} {key}: unknown key '{key}'{nearest(key, valid)}")
        present = list(dict.fromkeys(_value(r, key) for r in exp.runs))
        if not any(v in values for v in present):
            asked = ", ".join(f"{key}={shown_value(v)}" for v in values)
            raise ParameterError(
                f"{option} {asked}: matches no run of {exp.path}; values of {key}: "
                f"{', '.join(shown_value(v) for v in present[:12])}" + (" ..." if len(present) > 12 else "")
            )
    runs = tuple(r for r in exp.runs if all(_value(r, k) in vs for k, vs in only.items()))
    if not runs:
        asked = " ".join(f"{k}={'|'.join(map(shown_value, vs))}" for k, vs in only.items())
        raise ParameterError(f"{option} {asked}: no run of {exp.path} matches all of them")
    return dataclasses.replace(exp, runs=runs)


def varying(runs: tuple[Run, ...] | list[Run]) -> list[str]:
    """The dotted names of the parameters that take more than one value over the runs in
    which they act (fcomp.model.relevance), in field order."""
    flats = [acting(r.params) for r in runs]
    if not flats:
        return []
    return [k for k in flats[0] if len({repr(f[k]) for f in flats if f[k] is not None}) > 1]


__all__ = ["select", "varying"]
