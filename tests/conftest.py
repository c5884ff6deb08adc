"""Shared fixtures: a small, fast sweep config (Coulomb friction, coarse step, short horizon);
no FCOMP_SPECIALISE from the shell that started pytest (it would compile a kernel for
every combination of model choices a test runs, fcomp.sim.specialise)."""

from __future__ import annotations

from pathlib import Path

import pytest

SMALL = """
name = "small"
paper_table = 2

[base]
"friction.model" = "coulomb"
"controller.Kp" = 4.0
"controller.Kv" = 20.0
"reference.filter" = false
"solver.step" = 1e-3
"solver.horizon" = 4.0

[cases.no_friction]
"friction.model" = "none"
"observer.compensation" = false

[cases.exact]
"predictor.name" = "exact"

[cases.pade1]
"predictor.name" = "pade1"

[[sweep]]
case = ["no_friction"]
"measurement.delay" = [0.1, 0.2]

[[sweep]]
"observer.k" = [1, 5]
case = ["exact", "pade1"]
"measurement.delay" = [0.1, 0.2]

[[override]]
where = { case = "pade1", "observer.k" = 5, "measurement.delay" = 0.2 }
set = { "predictor.N" = 1 }
"""


@pytest.fixture(autouse=True)
def _no_specialise_from_the_shell(monkeypatch):
    monkeypatch.delenv("FCOMP_SPECIALISE", raising=False)


@pytest.fixture
def small_config(tmp_path: Path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path

