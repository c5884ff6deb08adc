"""Interrupted and concurrent sweeps, end to end in real subprocesses (issue 6)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pyarrow.feather as feather
import pytest

from fcomp.sweep import store

pytestmark = pytest.mark.slow

CONFIG = """
name = "long"
[base]
"friction.model" = "lugre"
"controller.Kp" = 4.0
"controller.Kv" = 20.0
"reference.filter" = false
"solver.step" = 1e-5
"solver.horizon" = 2.0
[[sweep]]
"observer.k" = [1, 2, 3, 4, 5, 6]
"predictor.name" = ["exact", "pade1", "euler"]
[table]
rows = ["observer.k", "predictor.name"]
"""


def _fcomp(*args: str) -> list[str]:
    return [sys.executable, "-m", "fcomp.cli", *args]


def _table(out: Path) -> pd.DataFrame:
    df, _ = store.read_table(out / "long" / "metrics.parquet")
    return df.drop(columns=["wall_time"])


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("ref")
    cfg = root / "long.toml"
    cfg.write_text(CONFIG)
    subprocess.run(_fcomp("sweep", str(cfg), "--out", str(root / "out"), "--quiet"),
                   check=True, capture_output=True)
    return cfg, _table(root / "out")


@pytest.mark.parametrize("sig, jobs", [(signal.SIGINT, "2"), (signal.SIGTERM, "2"),
                                       (signal.SIGKILL, "2"), (signal.SIGINT, "1")])
def test_interrupt_then_resume_equals_uninterrupted(reference_run, tmp_path, sig, jobs):
    cfg, expected = reference_run
    out = tmp_path / "out"
    backend = "loky" if jobs != "1" else "sequential"  # auto would run 18 short runs in-process
    proc = subprocess.Popen(_fcomp("sweep", str(cfg), "--out", str(out), "--jobs", jobs,
                                   "--backend", backend, "--quiet"), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    runs = out / "long" / "runs"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(runs.glob("*.arrow"))) < 3:
        time.sleep(0.05)
    if sig == signal.SIGKILL:  # kill -9 of the whole job: the driver and its loky workers
        os.killpg(proc.pid, signal.SIGKILL)
    else:
        proc.send_signal(sig)
    proc.communicate(timeout=60)
    if sig != signal.SIGKILL:
        assert proc.returncode == 130
    finished = list(runs.glob("*.arrow"))
    assert 3 <= len(finished) < 18
    for f in finished:  # every persisted run is a complete, readable file
        assert feather.read_table(f).num_rows == 1
    assert not (out / "long" / "metrics.parquet").exists()  # no table from a partial sweep
    res = subprocess.run(_fcomp("sweep", str(cfg), "--out", str(out), "--quiet"),
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert f"{len(finished)} already done" in res.stderr  # the summary is on stderr
    pd.testing.assert_frame_equal(_table(out), expected)


def test_two_concurrent_sweeps_share_a_directory(reference_run, tmp_path):
    cfg, expected = reference_run
    out = tmp_path / "out"
    procs = [subprocess.Popen(_fcomp("sweep", str(cfg), "--out", str(out), "--jobs", "1",
                                     "--quiet"), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for _ in range(2)]
    for p in procs:
        p.communicate(timeout=300)
        assert p.returncode == 0
    assert not [f for f in os.listdir(out / "long" / "runs") if f.endswith(".tmp")]
    pd.testing.assert_frame_equal(_table(out), expected)
