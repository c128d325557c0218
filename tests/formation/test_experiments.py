"""The experiment jobs and plots, on small inputs."""

import csv

import pytest

from rmr.formation.experiments import (experiment_jobs, fm_job, formation_job, hull_job,
                                       native_job, native_scenario, plot_fig44, plot_fm,
                                       plot_formation, plot_natives, write_csv)


def test_hull_job_compares_networks_and_algorithms():
    rows = {(r["network"], r["algorithm"]): r for r in hull_job((60, 0))}
    assert set(rows) == {("DT", "CV"), ("DT", "AR"), ("UDG", "CV"), ("UDG", "AR")}
    assert rows["DT", "CV"]["links"] < rows["UDG", "CV"]["links"]
    assert rows["DT", "CV"]["deliveries"] < rows["UDG", "CV"]["deliveries"]
    assert rows["DT", "CV"]["entries"] < rows["DT", "AR"]["entries"]
    assert rows["DT", "AR"]["largest"] == 60


def test_full_sweeps_cover_the_thesis_ranges():
    _, jobs = experiment_jobs("fig4.4", quick=False)
    assert {n for n, _ in jobs} >= {3, 1000} and len({s for _, s in jobs}) == 10
    _, jobs = experiment_jobs("formation", quick=False)
    assert min(n for _, n, _ in jobs) == 6 and max(n for _, n, _ in jobs) == 100


def test_plots_and_csv(tmp_path):
    pytest.importorskip("matplotlib")
    hull_rows = hull_job((10, 0)) + hull_job((20, 1))
    plot_fig44(hull_rows, tmp_path)
    formation_rows = formation_job(("default", 6, 0)) + formation_job(("default", 8, 1))
    plot_formation(formation_rows, tmp_path)
    fm_rows = fm_job((100, 4, 32, 50)) + fm_job((100, 16, 32, 50))
    plot_fm(fm_rows, tmp_path)
    write_csv(fm_rows, tmp_path / "fm.csv")
    for name in ("fig4.4.png", "formation.png", "fm.png", "fig4.4_summary.csv",
                 "formation_summary.csv"):
        assert (tmp_path / name).stat().st_size > 0
    with (tmp_path / "formation_summary.csv").open() as f:
        summary = list(csv.DictReader(f))
    assert [float(r["success_rate"]) for r in summary] == [1.0, 1.0]


def test_native_experiment_job_and_plot(tmp_path):
    pytest.importorskip("matplotlib")
    for n in (6, 20, 40):
        sc = native_scenario(n, 1)
        assert sc.count == n and sc.width >= 3.0
    _, jobs = experiment_jobs("natives", quick=True)
    assert {c for c, _, _ in jobs} == {"default", "thesis"} and min(n for _, n, _ in jobs) == 6
    rows = native_job(("default", 6, 0)) + native_job(("thesis", 6, 0))
    assert rows[0]["success"] and rows[0]["min_separation"] >= 2.0
    assert not rows[1]["success"] and "positions for 6 robots" in rows[1]["reason"]
    plot_natives(rows, tmp_path)
    assert (tmp_path / "natives.png").stat().st_size > 0
    with (tmp_path / "natives_summary.csv").open() as f:
        summary = {r["config"]: r for r in csv.DictReader(f)}
    assert float(summary["default"]["success_rate"]) == 1.0
    assert float(summary["thesis"]["success_rate"]) == 0.0
