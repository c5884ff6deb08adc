"""The Dask backend on a real LocalCluster over loopback gives the loky backend's table."""

from __future__ import annotations

import pandas as pd
import pytest
from typer.testing import CliRunner

from fcomp.sweep import store
from fcomp.cli import app

distributed = pytest.importorskip("dask.distributed")
pytestmark = pytest.mark.slow


def test_dask_cluster_matches_loky_and_resumes(small_config, tmp_path):
    runner = CliRunner()
    loky = tmp_path / "loky"
    assert runner.invoke(app, ["sweep", str(small_config), "--out", str(loky),
                               "--quiet"]).exit_code == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        out = tmp_path / "dask"
        args = ["sweep", str(small_config), "--out", str(out), "--backend", "dask",
                "--scheduler", cluster.scheduler_address, "--quiet"]
        res = runner.invoke(app, args)
        assert res.exit_code == 0, res.output
        again = runner.invoke(app, args)
        assert "0 ran, 10 already done" in again.output
    a, _ = store.read_table(loky / "small" / "table.parquet")
    b, _ = store.read_table(out / "small" / "table.parquet")
    pd.testing.assert_frame_equal(a, b)
    ma, _ = store.read_table(loky / "small" / "metrics.parquet")
    mb, _ = store.read_table(out / "small" / "metrics.parquet")
    cols = [c for c in ma.columns if c != "wall_time"]
    pd.testing.assert_frame_equal(ma[cols], mb[cols])


def test_local_cluster_workers_open_no_client_of_their_own():
    """joblib's wrapper of a task opens a Client on the worker unless fcomp's preload is
    there (fcomp.sweep.workers._no_worker_client: the teardown of those clients after an interrupt
    printed on the driver's stderr); with it the driver's client is the scheduler's only
    one. Two workers: on one, joblib would run the calls in the driver."""
    import joblib

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  preload=["fcomp.sweep.workers"]) as cluster, \
            distributed.Client(cluster) as client:
        with joblib.parallel_config(backend="dask"):
            assert joblib.Parallel(n_jobs=-1)(joblib.delayed(abs)(-i) for i in range(3)) \
                == [0, 1, 2]
        clients = client.run_on_scheduler(lambda dask_scheduler: list(dask_scheduler.clients))
    assert [c for c in clients if c != "fire-and-forget"] == [client.id]
