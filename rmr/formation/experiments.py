"""The chapter-4 experiments: sweeps in worker processes, CSV and PNG out.

Not robot code. Each experiment is a list of independent jobs (one
placement, one seed, one parameter point) run by a process pool behind a
progress bar; the rows go to NAME.csv and the figure to NAME.png in the
output directory.

    fig4.4      Fig. 4.4(a) and (b): Algorithm 2 (CV) against the all-robots
                relay (AR), on the Gabriel network (DT) and the unit-disk
                network (UDG), 3 to 1,000 robots, 10 placements each
    formation   the whole pipeline (run.py) over seeds and sizes 6 to 100, with
                the defaults and with the thesis' parameters
    fm          Flajolet-Martin accuracy against Theorem 4.3.1 for several k
    natives     the native form_circle through the physical host, as `rmr run
                --world` runs it (scenes.py), 6 to 30 robots,
                with the defaults and with the thesis' parameters
"""

from __future__ import annotations

import csv
import math
import multiprocessing
import time

from pathlib import Path
from typing import Callable

import numpy as np

from rmr.formation.cardinality import SIGMA_INFINITY, error_bound, log2_estimates
from rmr.formation.hull import distributed_hull
from rmr.formation.network import build_network, range_graph
from rmr.formation.run import FormationSettings, random_placement

EXPERIMENTS = ("fig4.4", "formation", "fm", "natives")


class MissingPlotting(RuntimeError):
    pass


# ---------------------------------------------------------------- jobs

def hull_job(job: tuple[int, int]) -> list[dict]:
    n, seed = job
    settings = FormationSettings()
    positions = random_placement(n, 1000 + seed, settings)
    networks = {"DT": build_network(positions, settings.active_range),
                "UDG": range_graph(positions, settings.active_range)}
    rows = []
    for network, links in networks.items():
        for algorithm in ("CV", "AR"):
            started = time.perf_counter()
            outcome = distributed_hull(positions, links, relay=algorithm == "AR")
            ledger = outcome.ledger
            rows.append(dict(
                n=n, placement=seed, network=network, algorithm=algorithm,
                links=sum(len(v) for v in links.values()) // 2,
                transmissions=ledger.transmissions, deliveries=ledger.deliveries,
                entries=ledger.entries, mean_size=round(ledger.mean_size, 3),
                largest=ledger.largest, rounds=outcome.rounds,
                wrong_first_returns=sum(outcome.first_return[i] != outcome.knowledge[i]
                                        for i in positions),
                wakeups=outcome.wakeups,
                seconds=round(time.perf_counter() - started, 3)))
    return rows


# the configurations of the formation sweep: form_circle's options ([actions.form_circle])
FORMATION_CONFIGS = {
    "default": {},
    "thesis": {"thesis": True},
    # the thesis' k, l and γ with only the slot widened from 2R to 2.2R
    "thesis-2.2R": {"thesis": True, "slot_radii": 2.2},
}


def formation_run(config: str, n: int, seed: int, until: float | None = None):
    """One run of the formation sweep: form_circle on the physical host (the
    host `rmr run --world` uses), on `native_scenario(n, seed)`."""
    from rmr.formation.scenes import run_natives
    return run_natives(native_scenario(n, seed), [("form_circle", (0.06,))],
                       options=FORMATION_CONFIGS[config],
                       until=max(400.0, 40.0 * n) if until is None else until)


def formation_job(job: tuple[str, int, int]) -> list[dict]:
    config, n, seed = job
    started = time.perf_counter()
    row = circle_row(formation_run(config, n, seed))
    row = {"config": config, "n": n, "seed": seed, **row}
    row["wall_seconds"] = round(time.perf_counter() - started, 3)
    return [row]


def circle_row(run) -> dict:
    """The referee's measures of a form_circle run (scenes.NativeRun)."""
    from rmr.formation.scenes import circle_quality
    n = run.n
    q = circle_quality(run.poses, 0.07)
    robots = [r[0] for r in run.natives]
    agreed = [r.agreed_at for r in robots if r.agreed_at is not None]
    success = (run.finished and q["worst_gap_error"] <= 0.05 and q["radial_error"] <= 0.25 * 0.07
               and run.closest >= 0.14 and run.contacts == 0 and run.obstacle_contacts == 0)
    circle = robots[0].circle
    n_hat = circle.n_estimate if circle is not None else math.nan
    return dict(success=success, reason="; ".join(run.failures[:1]),
                seconds=round(run.time, 2),
                agreed_at=round(max(agreed), 2) if agreed else math.nan,
                radius=q["radius"], radius_error=q["radial_error"] / 0.07,
                worst_gap_error=q["worst_gap_error"], min_separation=run.closest / 0.07,
                contacts=run.contacts + run.obstacle_contacts,
                messages_per_robot=run.messages / n, bytes_per_robot=run.message_bytes / n,
                retransmissions=sum(r.link.stats.retransmissions for r in robots),
                restarts=sum(r.restarts for r in robots), n_ratio=n_hat / n,
                fm_estimate=circle.fm_estimate if circle is not None else math.nan,
                distance_ratio=run.distance_ratio)


def fm_job(job: tuple[int, int, int, int]) -> list[dict]:
    n, k, l, seeds = job
    e = log2_estimates(n, k, l, np.arange(seeds))
    estimates = 2.0 ** e
    rows = []
    for alpha in (0.05, 0.1):
        beta = error_bound(k, alpha)
        rows.append(dict(
            n=n, k=k, l=l, seeds=seeds, alpha=alpha,
            log2_bias=float(e.mean() - math.log2(n)),
            log2_spread=float(e.std(ddof=1)),
            predicted_spread=SIGMA_INFINITY / math.sqrt(k),
            theorem_beta=beta,
            coverage=float(np.mean(np.abs(estimates - n) <= beta * n)),
            mean_abs_relative_error=float(np.mean(np.abs(estimates - n) / n)),
            p10_relative_error=float(np.percentile(estimates / n - 1, 10)),
            p90_relative_error=float(np.percentile(estimates / n - 1, 90)),
            under_estimates=float(np.mean(estimates < n)),
            under_with_3_sigma_margin=float(np.mean(
                estimates * 2.0 ** (3 * SIGMA_INFINITY / math.sqrt(k)) < n)),
            saturated=float(np.mean(e >= l + math.log2(1.2897) - 1e-9))))
    return rows


NATIVE_SCENARIO = """
name = "natives{n}"
seed = {seed}
[arena]
width = {side}
height = {side}
[robots]
profile = "pibot"
count = {n}
placement = "random"
region = [{lo}, {lo}, {hi}, {hi}]
[sensing]
range = 0.5
position_noise = 0.005
heading_noise = 0.02
[radio]
range = {radio}
loss = 0.05
bandwidth = 31250
latency = 0.005
"""


def native_scenario_text(n: int, seed: int, options: dict | None = None) -> str:
    """An arena that holds the circle n robots form (radius about
    0.043 n m with the default slot and margin), the robots placed at random
    in its middle, the radio reaching across the circle; `options` as its
    [actions.form_circle] table."""
    radius = 0.1 / math.sin(math.pi / (1.4 * n))
    side = round(max(3.0, 2 * radius + 1.6), 2)
    half = max(0.4, 0.17 * math.sqrt(n))
    text = NATIVE_SCENARIO.format(
        n=n, seed=seed, side=side, lo=round(side / 2 - half, 3), hi=round(side / 2 + half, 3),
        radio=round(2 * radius + 0.6, 2))
    if options:
        text += "[actions.form_circle]\n" + "".join(
            f"{k} = {str(v).lower() if isinstance(v, bool) else v}\n" for k, v in options.items())
    return text


def native_scenario(n: int, seed: int):
    from rmr.sim.scenario import parse_scenario
    sc, diags = parse_scenario(native_scenario_text(n, seed))
    if sc is None:
        raise ValueError("; ".join(d.message for d in diags))
    return sc


def native_job(job: tuple[str, int, int]) -> list[dict]:
    from rmr.formation.scenes import run_natives
    config, n, seed = job
    started = time.perf_counter()
    options = {"thesis": True} if config == "thesis" else {}
    run = run_natives(native_scenario(n, seed), [("form_circle", (0.06,))], options=options,
                      until=max(400.0, 40.0 * n))
    row = circle_row(run)
    row.pop("fm_estimate"), row.pop("distance_ratio")
    return [dict(config=config, n=n, seed=seed, **row,
                 wall_seconds=round(time.perf_counter() - started, 2))]


def summarize_natives(rows: list[dict]) -> list[dict]:
    out = []
    for config in sorted({r["config"] for r in rows}):
        for n in sorted({r["n"] for r in rows if r["config"] == config}):
            sel = [r for r in rows if r["config"] == config and r["n"] == n]
            ok = [r for r in sel if r["success"]]

            def mean(key, among=ok):
                vals = [float(r[key]) for r in among if not math.isnan(float(r[key]))]
                return float(np.mean(vals)) if vals else math.nan
            out.append(dict(config=config, n=n, runs=len(sel), success_rate=len(ok) / len(sel),
                            seconds=mean("seconds"), agreed_at=mean("agreed_at", sel),
                            radius_error=max((r["radius_error"] for r in ok), default=math.nan),
                            worst_gap_error=max((r["worst_gap_error"] for r in ok), default=math.nan),
                            min_separation=min(float(r["min_separation"]) for r in sel),
                            messages_per_robot=mean("messages_per_robot", sel),
                            bytes_per_robot=mean("bytes_per_robot", sel),
                            n_ratio=mean("n_ratio", sel),
                            failures="; ".join(sorted({r["reason"].split(": ", 1)[-1][:80]
                                                      for r in sel if not r["success"]}))))
    return out


def plot_natives(rows: list[dict], out: Path) -> None:
    plt = _pyplot()
    summary = summarize_natives(rows)
    panels = [("success_rate", "success rate"), ("seconds", "time to DONE (s, simulated)"),
              ("worst_gap_error", "worst gap error / (2π/n)"),
              ("min_separation", "min separation (robot radii)"),
              ("messages_per_robot", "radio messages per robot"),
              ("bytes_per_robot", "radio bytes per robot")]
    _plot_quality(plt, summary, panels, out / "natives.png",
                  "native form_circle on the pymunk world, 5 % radio loss, 5 mm pose noise")
    write_csv(summary, out / "natives_summary.csv")


def experiment_jobs(name: str, quick: bool) -> tuple[Callable, list]:
    if name == "fig4.4":
        sizes = [3, 5, 10, 20, 50, 100, 200] + ([] if quick else [500, 1000])
        placements = 3 if quick else 10
        jobs = [(n, s) for n in sizes for s in range(placements)]
        return hull_job, sorted(jobs, key=lambda j: -j[0])
    if name == "formation":
        sizes = [6, 8, 10, 15, 20, 30] + ([40, 50] if quick else [40, 50, 75, 100])
        seeds = 5 if quick else 20
        jobs = [("default", n, s) for n in sizes for s in range(seeds)]
        jobs += [(config, n, s) for config in ("thesis", "thesis-2.2R")
                 for n in sizes[:6] for s in range(min(seeds, 5))]
        return formation_job, sorted(jobs, key=lambda j: -j[1])
    if name == "fm":
        seeds = 200 if quick else 1000
        jobs = [(n, k, l, seeds) for n in (10, 100, 1000) for l in (10, 32)
                for k in (1, 2, 4, 8, 16, 32, 64, 128, 256)]
        return fm_job, jobs
    if name == "natives":
        sizes = [6, 8, 10, 12] + ([] if quick else [16, 20, 30])
        seeds = 4 if quick else 10
        jobs = [("default", n, s) for n in sizes for s in range(seeds)]
        jobs += [("thesis", n, s) for n in (6, 8) for s in range(min(seeds, 5))]
        return native_job, sorted(jobs, key=lambda j: -j[1])
    raise KeyError(name)


# ---------------------------------------------------------------- running

def run_jobs(function: Callable, jobs: list, workers: int, label: str,
             cluster: str | None = None) -> list[dict]:
    """Run every job; rows come back in job order wherever the jobs ran (one
    process, a local pool of `workers`, or the dask.distributed scheduler at
    `cluster`), so the same seeds give the same CSV."""
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    from rmr.diagnostics.render import console
    results: list[list[dict] | None] = [None] * len(jobs)
    columns = (TextColumn(f"[bold]{label}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, console=console(stderr=True)) as progress:
        task = progress.add_task(label, total=len(jobs))
        if cluster is not None:
            for i, result in _on_cluster(function, jobs, cluster):
                results[i] = result
                progress.advance(task)
        elif workers <= 1:
            for i, job in enumerate(jobs):
                results[i] = function(job)
                progress.advance(task)
        else:
            with multiprocessing.get_context("spawn").Pool(workers) as pool:
                for i, result in pool.imap_unordered(_indexed, [(function, i, j)
                                                                for i, j in enumerate(jobs)]):
                    results[i] = result
                    progress.advance(task)
    return [row for rows in results for row in rows]


def _indexed(item):
    function, i, job = item
    return i, function(job)


class ClusterError(RuntimeError):
    """The dask.distributed scheduler cannot be reached or a job failed there."""


def _on_cluster(function: Callable, jobs: list, address: str):
    """(index, rows) per job as they finish on a dask.distributed cluster."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ClusterError("--cluster needs dask.distributed: pip install 'rmr[cluster]'") from None
    try:
        client = Client(address, timeout="5s")
    except (OSError, TimeoutError, ValueError) as e:
        raise ClusterError(f"cannot reach the dask scheduler at {address}: {e}") from None
    try:
        futures = client.map(_indexed, [(function, i, j) for i, j in enumerate(jobs)], pure=False)
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as e:  # noqa: BLE001 - a job's own failure, reported as such
                raise ClusterError(f"a job failed on the cluster: {type(e).__name__}: {e}") from None
    finally:
        client.close()


def write_csv(rows: list[dict], path: Path) -> None:
    keys: list[str] = []
    for row in rows:
        keys.extend(k for k in row if k not in keys)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)


def _pyplot():
    try:
        import matplotlib
    except ImportError as e:
        raise MissingPlotting("the experiments draw their figures with matplotlib, which is not "
                              "installed: pip install 'rmr[experiments]'") from e
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


# ---------------------------------------------------------------- summaries and plots

def summarize_fig44(rows: list[dict]) -> list[dict]:
    out = []
    for n, network, algorithm in sorted({(r["n"], r["network"], r["algorithm"]) for r in rows}):
        sel = [r for r in rows if (r["n"], r["network"], r["algorithm"]) == (n, network, algorithm)]
        out.append(dict(n=n, network=network, algorithm=algorithm, placements=len(sel),
                        **{f"mean_{v}": float(np.mean([r[v] for r in sel]))
                           for v in ("links", "transmissions", "deliveries", "entries",
                                     "mean_size", "largest", "rounds",
                                     "wrong_first_returns", "wakeups")}))
    return out


# Two series that can coincide (the same counts, or the same estimates) are
# drawn as a wide pale band underneath and a thin line with small markers on
# top: where they agree the band shows around the line, so neither hides.
UNDER = dict(lw=6, alpha=0.35, markersize=10, zorder=2)
OVER = dict(lw=1.5, markersize=4, zorder=3)


def figure_fig44(rows: list[dict]):
    plt = _pyplot()
    summary = summarize_fig44(rows)

    def series(network, algorithm, value):
        sel = sorted((r for r in summary if r["network"] == network and r["algorithm"] == algorithm),
                     key=lambda r: r["n"])
        return [r["n"] for r in sel], [r[value] for r in sel]

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for network, colour in (("DT", "tab:blue"), ("UDG", "tab:red")):
        ax[0].loglog(*series(network, "CV", "mean_deliveries"), "o-", color=colour,
                     label=f"{network}: link messages")
        ax[0].loglog(*series(network, "CV", "mean_transmissions"), "s--", color=colour,
                     label=f"{network}: broadcasts")
    ax[0].set(title="Fig. 4.4(a) hull algorithm (CV), DT vs UDG", xlabel="robots",
              ylabel="messages (mean over placements)")
    ax[0].legend(fontsize=8)
    # CV and AR send the same link messages on DT: CV is the band, AR the line on it
    for algorithm, colour, style in (("CV", "tab:green", UNDER), ("AR", "tab:purple", OVER)):
        ax[1].loglog(*series("DT", algorithm, "mean_deliveries"), "o-", color=colour,
                     label=f"{algorithm}: link messages", **style)
        ax[1].loglog(*series("DT", algorithm, "mean_entries"), "^:", color=colour,
                     label=f"{algorithm}: total size (entries)", **OVER)
    ax[1].set(title="Fig. 4.4(b) CV vs AR on DT", xlabel="robots",
              ylabel="messages, or entries carried (mean over placements)")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_fig44(rows: list[dict], out: Path) -> None:
    fig = figure_fig44(rows)
    fig.savefig(out / "fig4.4.png", dpi=130)
    _pyplot().close(fig)
    write_csv(summarize_fig44(rows), out / "fig4.4_summary.csv")


def summarize_formation(rows: list[dict]) -> list[dict]:
    out = []
    for config in sorted({r["config"] for r in rows}):
        for n in sorted({r["n"] for r in rows if r["config"] == config}):
            sel = [r for r in rows if r["config"] == config and r["n"] == n]
            ok = [r for r in sel if r["success"]]

            def mean(key, among=ok):
                vals = [float(r[key]) for r in among]
                return float(np.mean(vals)) if vals else math.nan

            out.append(dict(
                config=config, n=n, runs=len(sel), success_rate=len(ok) / len(sel),
                seconds=mean("seconds"), agreed_at=mean("agreed_at"),
                radius_error=max((r["radius_error"] for r in ok), default=math.nan),
                worst_gap_error=max((r["worst_gap_error"] for r in ok), default=math.nan),
                min_separation=min(float(r["min_separation"]) for r in sel),
                distance_ratio=mean("distance_ratio"),
                messages_per_robot=mean("messages_per_robot", sel),
                n_ratio=mean("n_ratio", sel),
                failures="; ".join(sorted({r["reason"] for r in sel if not r["success"]}))))
    return out


def plot_formation(rows: list[dict], out: Path) -> None:
    plt = _pyplot()
    summary = summarize_formation(rows)
    panels = [("success_rate", "success rate"), ("seconds", "time to converge (s)"),
              ("worst_gap_error", "worst gap error / (2π/n)"),
              ("min_separation", "min separation (robot radii)"),
              ("distance_ratio", "distance / assignment bound"),
              ("messages_per_robot", "messages per robot")]
    _plot_quality(plt, summary, panels, out / "formation.png")
    write_csv(summary, out / "formation_summary.csv")


def _plot_quality(plt, summary: list[dict], panels, path: Path, title: str | None = None) -> None:
    """Six panels of a quality summary against the number of robots, the
    default settings beside the thesis' ones, with the pass lines drawn."""
    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    for ax, (key, panel_title) in zip(axes.ravel(), panels):
        for config, style in (("default", "o-"), ("thesis", "s--")):
            sel = sorted((r for r in summary if r["config"] == config), key=lambda r: r["n"])
            if sel:
                ax.plot([r["n"] for r in sel], [r[key] for r in sel], style, label=config)
        if key == "min_separation":
            ax.axhline(2.0, color="k", lw=0.8, ls=":")
        if key == "worst_gap_error":
            ax.axhline(0.05, color="k", lw=0.8, ls=":")
        ax.set(title=panel_title, xlabel="robots")
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def figure_fm(rows: list[dict]):
    plt = _pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    # l = 10 and l = 32 bitmaps give the same estimates while n is small (n = 10):
    # l = 32 is the band, l = 10 the line on it
    for n, colour in ((10, "tab:orange"), (100, "tab:green"), (1000, "tab:blue")):
        for l, style, kw in ((32, "o-", UNDER), (10, "x:", OVER)):
            sel = sorted((r for r in rows if r["n"] == n and r["l"] == l and r["alpha"] == 0.05),
                         key=lambda r: r["k"])
            ks = [r["k"] for r in sel]
            label = f"n={n}, l={l}"
            ax[0].loglog(ks, [r["log2_spread"] for r in sel], style, color=colour, label=label, **kw)
            ax[1].semilogx(ks, [r["coverage"] for r in sel], style, color=colour, label=label, **kw)
            ax[2].semilogx(ks, [r["log2_bias"] for r in sel], style, color=colour, label=label, **kw)
    ks = sorted({r["k"] for r in rows})
    ax[0].loglog(ks, [SIGMA_INFINITY / math.sqrt(k) for k in ks], "k-", lw=1.2, label="1.12/√k",
                 zorder=4)
    ax[0].set(title="spread of log2 n̂", xlabel="k (bitmaps)",
              ylabel="standard deviation of log2 n̂")
    ax[1].axhline(0.95, color="k", lw=1, ls=":")
    ax[1].set(title="Pr[|n̂−n| ≤ β(k)n], Theorem 4.3.1 at α=5 %", xlabel="k (bitmaps)",
              ylabel="fraction of runs within β(k)·n", ylim=(0, 1.02))
    ax[2].axhline(0.0, color="k", lw=0.8, ls=":")
    ax[2].set(title="bias of log2 n̂", xlabel="k (bitmaps)", ylabel="mean of log2 n̂ − log2 n")
    for a in ax:
        a.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_fm(rows: list[dict], out: Path) -> None:
    fig = figure_fm(rows)
    fig.savefig(out / "fm.png", dpi=130)
    _pyplot().close(fig)


PLOTS = {"fig4.4": plot_fig44, "formation": plot_formation, "fm": plot_fm, "natives": plot_natives}


def run_experiment(name: str, out: Path, *, quick: bool = False, workers: int = 2,
                   cluster: str | None = None) -> Path:
    """Run one experiment, write NAME.csv and NAME.png under `out`; its runs
    go to the dask.distributed scheduler at `cluster` when one is given."""
    _pyplot()
    out.mkdir(parents=True, exist_ok=True)
    function, jobs = experiment_jobs(name, quick)
    rows = run_jobs(function, jobs, workers, name, cluster)
    write_csv(rows, out / f"{name}.csv")
    PLOTS[name](rows, out)
    return out / f"{name}.png"
