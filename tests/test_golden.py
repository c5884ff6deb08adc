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
