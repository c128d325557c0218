"""The Markdown tables of docs/formation.md ("Measured accuracy"), from the
CSV an experiment wrote (rmr/formation/experiments.py): what
`rmr experiment NAME --markdown` prints.

    fig4.4   (a) DT against UDG and (b) CV against AR, at 10, 100 and 1,000 robots
    fm       the FM estimator at the (n, k, l) of FM_ROWS, α = 5 %
    formation, natives   one row per configuration and size
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from rmr.formation.experiments import summarize_fig44, summarize_formation, summarize_natives

FIG44_SIZES = (10, 100, 1000)
FM_ROWS = ((100, 4, 10), (100, 16, 32), (100, 64, 32), (100, 256, 32),
           (1000, 4, 10), (1000, 4, 32), (1000, 64, 32))


def _value(text: str):
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def read_rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return [{k: _value(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _sig(x: float) -> str:
    """Three significant digits, thousands separated: 12.6, 1,070, 17,485,522."""
    if math.isnan(x):
        return "–"
    return f"{x:,.0f}" if abs(x) >= 100 else f"{x:.3g}"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + " ---: |" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def fig44(rows: list[dict], part: str) -> str:
    summary = {(r["n"], r["network"], r["algorithm"]): r for r in summarize_fig44(rows)}
    sizes = [n for n in FIG44_SIZES if (n, "DT", "CV") in summary]
    if part == "a":
        header = ["robots", "DT links", "UDG links", "DT link messages", "UDG link messages",
                  "DT broadcasts", "UDG broadcasts"]
        keys = [(net, v) for v in ("mean_links", "mean_deliveries", "mean_transmissions")
                for net in ("DT", "UDG")]
        body = [[f"{n:,}", *(_sig(summary[(n, net, "CV")][v]) for net, v in keys)] for n in sizes]
    else:
        header = ["robots", "CV link messages", "AR link messages", "CV total size (entries)",
                  "AR total size", "CV largest", "AR largest"]
        keys = [(alg, v) for v in ("mean_deliveries", "mean_entries", "mean_largest")
                for alg in ("CV", "AR")]
        body = [[f"{n:,}", *(_sig(summary[(n, "DT", alg)][v]) for alg, v in keys)] for n in sizes]
    return _table(header, body)


def fm(rows: list[dict]) -> str:
    by = {(r["n"], r["k"], r["l"]): r for r in rows if r["alpha"] == 0.05}
    header = ["n", "k", "l", "spread of log2 n̂ (measured)", "1.12/√k", "β(k)", "coverage",
              "P[n̂ < n]", "saturated"]
    body = []
    for key in FM_ROWS:
        if key not in by:
            continue
        r = by[key]
        body.append([f"{key[0]:,}", str(key[1]), str(key[2]), f"{r['log2_spread']:.3f}",
                     f"{r['predicted_spread']:.3f}", f"{r['theorem_beta']:.2f}",
                     f"{r['coverage']:.3f}", f"{r['under_estimates']:.2f}",
                     "0" if r["saturated"] == 0 else f"{r['saturated']:.2f}"])
    return _table(header, body)


def _label(config: str, n: int) -> str:
    return str(n) if config == "default" else f"{config} {n}"


def _order(summary: list[dict]) -> list[dict]:
    return sorted(summary, key=lambda r: (r["config"] != "default", r["config"], r["n"]))


def formation(rows: list[dict]) -> str:
    header = ["robots", "success", "time (s)", "worst gap error", "min separation (R)",
              "distance / bound", "messages per robot", "n̂ / n"]
    body = [[_label(r["config"], r["n"]), f"{round(r['success_rate'] * r['runs'])}/{r['runs']}",
             "–" if math.isnan(r["seconds"]) else f"{r['seconds']:.1f}",
             "–" if math.isnan(r["worst_gap_error"]) else f"{r['worst_gap_error']:.0e}",
             f"{r['min_separation']:.4f}",
             "–" if math.isnan(r["distance_ratio"]) else f"{r['distance_ratio']:.2f}",
             f"{r['messages_per_robot']:.1f}", f"{r['n_ratio']:.2f}"]
            for r in _order(summarize_formation(rows))]
    return _table(header, body)


def natives(rows: list[dict]) -> str:
    header = ["robots", "success", "time to DONE (s)", "agreement at (s)", "worst gap error",
              "worst radial error (R)", "min separation (R)", "radio messages / robot",
              "bytes / robot", "n̂ / n"]

    def opt(x, fmt):
        return "–" if math.isnan(x) else format(x, fmt)
    body = [[_label(r["config"], r["n"]), f"{round(r['success_rate'] * r['runs'])}/{r['runs']}",
             opt(r["seconds"], ".1f"), opt(r["agreed_at"], ".1f"),
             "–" if math.isnan(r["worst_gap_error"]) else f"{100 * r['worst_gap_error']:.1f} %",
             opt(r["radius_error"], ".3f"), f"{r['min_separation']:.2f}",
             f"{r['messages_per_robot']:,.0f}", f"{r['bytes_per_robot']:,.0f}",
             opt(r["n_ratio"], ".2f")]
            for r in _order(summarize_natives(rows))]
    return _table(header, body)


def markdown(name: str, out: Path) -> str:
    """The table(s) of experiment `name` from out/NAME.csv; fig4.4 gives both."""
    rows = read_rows(out / f"{name}.csv")
    if name == "fig4.4":
        return fig44(rows, "a") + "\n\n" + fig44(rows, "b")
    return {"fm": fm, "formation": formation, "natives": natives}[name](rows)
