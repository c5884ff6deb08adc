"""The kernel against its committed golden logs (tests/golden/kernel_logs.npz).

A golden file catches change, it proves nothing: scripts/golden_logs.py wrote it from
configurations that between them use every registered model choice, and any refactoring
of the kernel that is meant to leave the numbers alone must reproduce it bit for bit.
Regenerate it only for a deliberate change of numbers, and say so in the commit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fcomp import simulate

GOLDEN = np.load(Path(__file__).parent / "golden" / "kernel_logs.npz")
CONFIGS = json.loads(str(GOLDEN["configs"]))
COLUMNS = json.loads(str(GOLDEN["columns"]))


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_kernel_reproduces_golden_log_bit_for_bit(name):
    r = simulate(CONFIGS[name])
    assert r.status == str(GOLDEN[f"{name}.status"])
    assert list(r.data) == COLUMNS
    log = np.column_stack([r.data[c] for c in COLUMNS])
    expected = GOLDEN[name]
    assert log.shape == expected.shape
    differ = ~((log == expected) | (np.isnan(log) & np.isnan(expected)))
    assert not differ.any(), f"{differ.sum()} values differ, first at row/col {np.argwhere(differ)[0]}"


def test_golden_configs_use_every_registered_choice():
    """Between them the golden configurations use every name of every registered choice
    (fcomp.model.registry.CHOICES: friction model, observer function and sign, predictor,
    reference, controller form, method, delay interpolation), defaults included, so that a
    refactoring of any block is caught by some golden log."""
    from fcomp.model.params import flatten, make_params
    from fcomp.model.registry import CHOICES

    used = {key: set() for key in CHOICES}
    for over in CONFIGS.values():
        flat = flatten(make_params(over))
        for key in CHOICES:
            used[key].add(flat[key])
    missing = {key: sorted(set(names) - used[key]) for key, names in CHOICES.items()
               if set(names) - used[key]}
    assert not missing, missing
