"""`rmr experiment --cluster`: the same runs on a dask.distributed cluster
give the same CSV as the local process pool."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

from rmr.formation import experiments  # noqa: E402

TIMING = {"wall_seconds"}          # measured, not computed: differs run to run


def _rows(path: Path) -> list[dict]:
    with path.open() as f:
        return [{k: v for k, v in row.items() if k not in TIMING} for row in csv.DictReader(f)]


@pytest.fixture
def small_fm(monkeypatch):
    """The fm experiment, cut to six jobs so the test stays short."""
    real = experiments.experiment_jobs

    def jobs(name, quick):
        function, all_jobs = real(name, quick)
        return function, [j for j in all_jobs if j[1] in (1, 4)][:6]
    monkeypatch.setattr(experiments, "experiment_jobs", jobs)


def test_an_experiment_on_a_local_cluster_gives_the_local_pools_csv(tmp_path, small_fm):
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        experiments.run_experiment("fm", tmp_path / "dask", quick=True, cluster=cluster.scheduler_address)
    experiments.run_experiment("fm", tmp_path / "pool", quick=True, workers=2)
    dask_rows = _rows(tmp_path / "dask" / "fm.csv")
    assert dask_rows and dask_rows == _rows(tmp_path / "pool" / "fm.csv")


def test_an_unreachable_cluster_is_a_clear_error(tmp_path, small_fm):
    with pytest.raises(experiments.ClusterError, match="cannot reach the dask scheduler"):
        experiments.run_experiment("fm", tmp_path, quick=True, cluster="tcp://127.0.0.1:9")
