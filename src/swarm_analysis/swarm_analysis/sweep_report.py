"""The closed-loop sweep's report (``swarm_analysis.sweep``): statistics per cell — a (scenario, condition)
— and per algorithm, FO-VPPSO against the others, the conditions against the first, sweep.md and the
box plots.

Per cell and algorithm: success and breach rates with 95 % Wilson intervals, every metric's median
with its bootstrap interval, and per metric the rank-sum p of FO-VPPSO against each other algorithm
(different plans: unpaired), Holm-corrected over the cell's comparisons, with the Vargha-Delaney
A12. Conditions (e.g. the safety filter off, a link loss) fly the same scenario, planner and seed, so
they are compared paired by seed: the Wilcoxon signed-rank p, Holm-corrected over the table, A12 and
the median paired difference.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from swarm_analysis.statistics import (
    a12,
    holm,
    median_interval,
    ranksum_p,
    signed_rank_p,
    statistics,
    wilson_interval,
)

REFERENCE = "fovppso"
# metric: (label, unit); every one compared between algorithms (rank sum) and conditions (signed rank)
METRICS = {
    "min_uav_separation_m": ("min UAV separation", "m"),
    "min_terrain_clearance_m": ("min terrain clearance", "m"),
    "min_obstacle_clearance_m": ("min obstacle clearance", "m"),
    "formation_rms_error_m": ("formation RMS error", "m"),
    "total_flown_length_km": ("flown length", "km"),
    "replans": ("replans", ""),
    "collisions": ("collided UAVs", ""),
    "planning_wall_s": ("planning wall time", "s"),
    "limit_breaches": ("breaches of a safety limit", ""),
    "filter_fallbacks": ("safety filter fallbacks", ""),
}


def _rate(count: int, trials: int) -> dict[str, Any]:
    """A rate with its 95 % Wilson interval (statistics.wilson_interval)."""
    low, high = wilson_interval(count, trials)
    return {"count": count, "trials": trials, "rate": count / trials if trials else None, "interval": [low, high]}


def summarise(records: list[dict[str, Any]], algorithms: list[str]) -> dict[str, Any]:
    """Per algorithm: success and breach rates with Wilson intervals, metric distributions with bootstrap
    intervals of the median; per metric against FO-VPPSO the rank-sum p, its Holm correction over the
    table's comparisons and the Vargha-Delaney A12 (statistics.py)."""
    done = {a: [r for r in records if r["algorithm"] == a and "failed" not in r and not r.get("refused")]
            for a in algorithms}
    result: dict[str, Any] = {}
    for algorithm, runs in done.items():
        breached = [r["limit_breaches"] > 0 for r in runs if r.get("limit_breaches") is not None]
        entry: dict[str, Any] = {"runs": len(runs), "failed": sum(1 for r in records if r["algorithm"] == algorithm
                                                                  and "failed" in r),
                                 "refused": sum(1 for r in records if r["algorithm"] == algorithm and r.get("refused")),
                                 "success_rate": float(np.mean([r["success"] for r in runs])) if runs else None,
                                 "success": _rate(sum(bool(r["success"]) for r in runs), len(runs)),
                                 "runs_below_a_limit": _rate(sum(breached), len(breached)),
                                 "metrics": {}}
        for metric in METRICS:
            values = np.array([r[metric] for r in runs if r.get(metric) is not None], dtype=float)
            entry["metrics"][metric] = statistics(values) | {"n": int(values.size),
                                                             "median_interval": list(median_interval(values))} \
                if values.size else {"n": 0}
        result[algorithm] = entry
    if REFERENCE in done:
        compared = [(a, m) for a in algorithms if a != REFERENCE for m in (*METRICS, "success")]
        tests = {}
        for algorithm, metric in compared:
            ref = np.array([r[metric] for r in done[REFERENCE] if r.get(metric) is not None], dtype=float)
            other = np.array([r[metric] for r in done[algorithm] if r.get(metric) is not None], dtype=float)
            tests[algorithm, metric] = (ranksum_p(ref, other)[0], a12(ref, other)) if ref.size and other.size \
                else (None, None)
        corrected = holm([math.nan if tests[key][0] is None else tests[key][0] for key in compared])
        for algorithm in {a for a, _ in compared}:
            keys = [key for key in compared if key[0] == algorithm]
            result[algorithm]["ranksum_p_vs_fovppso"] = {m: tests[a, m][0] for a, m in keys}
            result[algorithm]["holm_p_vs_fovppso"] = {
                m: None if tests[a, m][0] is None else float(corrected[compared.index((a, m))]) for a, m in keys}
            result[algorithm]["a12_fovppso_vs"] = {m: tests[a, m][1] for a, m in keys}
    return result


def _cell(stats: dict[str, Any]) -> str:
    if not stats.get("n"):
        return "n/a"
    low, high = stats["median_interval"]
    return f"{stats['median']:.4g} ({low:.4g}–{high:.4g}) [{stats['best']:.4g}, {stats['worst']:.4g}]"


def _rate_cell(rate: dict[str, Any]) -> str:
    if not rate["trials"]:
        return "n/a"
    low, high = rate["interval"]
    bound = f"≤ {100 * high:.3g} %" if rate["count"] == 0 else f"{100 * low:.3g}–{100 * high:.3g} %"
    return f"{rate['count']}/{rate['trials']} ({bound})"


def cell_markdown(stats: dict[str, Any], records: list[dict[str, Any]]) -> list[str]:
    """The tables of one cell (scenario, condition): per algorithm, and FO-VPPSO against the others."""
    algorithms = list(stats)
    lines = ["| metric | " + " | ".join(algorithms) + " |", "|---|" + "---|" * len(algorithms)]
    lines.append("| runs flown (failed) | " + " | ".join(
        f"{stats[a]['runs']} ({stats[a]['failed']})" for a in algorithms) + " |")
    lines.append("| plans refused (infeasible) | " + " | ".join(str(stats[a]["refused"]) for a in algorithms) + " |")
    lines.append("| success | " + " | ".join(_rate_cell(stats[a]["success"]) for a in algorithms) + " |")
    lines.append("| runs below a safety limit | " + " | ".join(
        _rate_cell(stats[a]["runs_below_a_limit"]) for a in algorithms) + " |")
    for metric, (label, unit) in METRICS.items():
        lines.append(f"| {label}{f' ({unit})' if unit else ''} | " + " | ".join(
            _cell(stats[a]["metrics"][metric]) for a in algorithms) + " |")
    others = [a for a in algorithms if "ranksum_p_vs_fovppso" in stats[a]]
    if others:
        lines += ["", "| FO-VPPSO vs: p, Holm p, A12 | " + " | ".join(others) + " |", "|---|" + "---|" * len(others)]
        for metric in (*METRICS, "success"):
            label = METRICS[metric][0] if metric in METRICS else "success"
            lines.append(f"| {label} | " + " | ".join(
                "n/a" if stats[a]["ranksum_p_vs_fovppso"][metric] is None
                else f"{stats[a]['ranksum_p_vs_fovppso'][metric]:.3g}, {stats[a]['holm_p_vs_fovppso'][metric]:.3g}, "
                     f"{stats[a]['a12_fovppso_vs'][metric]:.2f}" for a in others) + " |")
    failed = [r for r in records if "failed" in r]
    if failed:
        lines += ["", "Failed runs:"] + [f"- {r['algorithm']} seed {r['seed']}: {r['failed']}" for r in failed]
    return lines


def sweep_markdown(report: dict[str, Any]) -> str:
    """sweep.md: the legend, then per cell (scenario, condition) its tables, then the conditions compared."""
    scenarios = [Path(s).name for s in report["settings"]["scenarios"]]
    lines = [f"# Closed-loop sweep: {', '.join(scenarios)}, {report['seeds']} seeds from {report['first_seed']}", "",
             "Rates: count/runs (95 % Wilson interval; a zero count: its upper bound). Metrics: median (95 % "
             "percentile-bootstrap interval) [min, max] over the finished runs. p: two-sided Wilcoxon rank-sum of "
             "FO-VPPSO vs the algorithm, Holm-corrected over the table's comparisons; A12: Vargha-Delaney "
             "P(FO-VPPSO's value > the other's) (0.5: no effect).", ""]
    cells = report["cells"]
    for cell in cells:
        if len(cells) > 1:
            lines += [f"## {cell['scenario']}, condition {cell['condition']}", ""]
        lines += [*cell_markdown(cell["statistics"], [r for r in report["runs"] if _in_cell(r, cell)]), ""]
    if report.get("conditions_compared"):
        lines += conditions_markdown(report["conditions_compared"])
    return "\n".join(lines).rstrip() + "\n"


def _in_cell(record: dict[str, Any], cell: dict[str, Any]) -> bool:
    return record.get("scenario", cell["scenario"]) == cell["scenario"] and \
        record.get("condition", cell["condition"]) == cell["condition"]


def cells(records: list[dict[str, Any]], scenarios: list[str], conditions: list[str],
          algorithms: list[str]) -> list[dict[str, Any]]:
    """Per (scenario, condition): its summarise() statistics."""
    return [{"scenario": scenario, "condition": condition, "statistics": summarise(
        [r for r in records if r.get("scenario", scenario) == scenario and r.get("condition", condition) == condition],
        algorithms)} for scenario in scenarios for condition in conditions]


def compare_conditions(records: list[dict[str, Any]], scenarios: list[str], conditions: list[str],
                       algorithms: list[str]) -> list[dict[str, Any]]:
    """Each condition against the first, per scenario, algorithm and metric: the runs paired by seed (same plan
    seed), the two-sided Wilcoxon signed-rank p, Holm-corrected over all these comparisons, and A12 of the
    condition against the first."""
    flown = [r for r in records if "failed" not in r and not r.get("refused")]

    def values(scenario: str, condition: str, algorithm: str, metric: str) -> dict[int, float]:
        return {r["seed"]: float(r[metric]) for r in flown if r.get("scenario") == scenario
                and r.get("condition") == condition and r["algorithm"] == algorithm and r.get(metric) is not None}

    rows = []
    for scenario, algorithm, condition, metric in itertools.product(scenarios, algorithms, conditions[1:],
                                                                   (*METRICS, "success")):
        base = values(scenario, conditions[0], algorithm, metric)
        other = values(scenario, condition, algorithm, metric)
        seeds = sorted(set(base) & set(other))
        x, y = np.array([other[k] for k in seeds]), np.array([base[k] for k in seeds])
        rows.append({"scenario": scenario, "algorithm": algorithm, "condition": condition, "against": conditions[0],
                     "metric": metric, "pairs": len(seeds), "p": signed_rank_p(x, y) if seeds else None,
                     "a12": a12(x, y) if seeds else None,
                     "median_difference": float(np.median(x - y)) if seeds else None})
    adjusted = holm([math.nan if row["p"] is None else row["p"] for row in rows])
    for row, p in zip(rows, adjusted, strict=True):
        row["holm_p"] = None if row["p"] is None else float(p)
    return rows


def conditions_markdown(rows: list[dict[str, Any]]) -> list[str]:
    lines = ["## Conditions compared (paired by seed)", "",
             "Each condition against the first: median of the paired differences, two-sided Wilcoxon signed-rank p "
             "(Holm-corrected over the table), A12 = P(the condition's value > the first's).", "",
             "| scenario | algorithm | condition vs | metric | pairs | median difference | p | Holm p | A12 |",
             "|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        if row["p"] is None:
            continue
        lines.append(f"| {row['scenario']} | {row['algorithm']} | {row['condition']} vs {row['against']} | "
                     f"{row['metric']} | {row['pairs']} | {row['median_difference']:.4g} | {row['p']:.3g} | "
                     f"{row['holm_p']:.3g} | {row['a12']:.2f} |")
    return [*lines, ""]


def write_box_plots(report: dict[str, Any], out: Path) -> list[Path]:
    """One box plot per metric and cell (box_<metric>.png; with several cells box_<scenario>_<condition>_...)."""
    from matplotlib.figure import Figure

    from swarm_analysis.figures import save_figure

    algorithms, paths = report["algorithms"], []
    for cell in report["cells"]:
        prefix = "" if len(report["cells"]) == 1 else f"{cell['scenario']}_{cell['condition']}_"
        records = [r for r in report["runs"] if _in_cell(r, cell)]
        for metric, (label, unit) in METRICS.items():
            groups = [[r[metric] for r in records if r["algorithm"] == a and "failed" not in r
                       and r.get(metric) is not None] for a in algorithms]
            if not any(groups):
                continue
            fig = Figure(figsize=(5, 3.5))
            axis = fig.add_subplot()
            axis.boxplot([g if g else [np.nan] for g in groups], tick_labels=algorithms)
            axis.set_ylabel(f"{label} ({unit})" if unit else label)
            axis.set_title(label if not prefix else f"{label}: {cell['scenario']}, {cell['condition']}")
            paths.append(save_figure(fig, out / f"box_{prefix}{metric}.png"))
    return paths


def scenario_labels(scenarios: list[Path]) -> list[str]:
    """The scenarios' labels in run names and reports (their file stems)."""
    return [Path(s).stem for s in scenarios]


def analysed(report: dict[str, Any]) -> dict[str, Any]:
    """The report with its records sorted and its statistics: per cell (``cells``; ``statistics``: the first
    cell's, the whole sweep's when it has one) and the conditions compared (sweep_report)."""
    settings = report["settings"]
    scenarios = scenario_labels([Path(s) for s in settings["scenarios"]])
    conditions = [name for name, _ in settings["conditions"]] or ["as given"]
    algorithms = settings["algorithms"]
    runs = sorted(report["runs"], key=lambda r: (scenarios.index(r["scenario"]), conditions.index(r["condition"]),
                                                  algorithms.index(r["algorithm"]), r["seed"]))
    per_cell = cells(runs, scenarios, conditions, algorithms)
    compared = compare_conditions(runs, scenarios, conditions, algorithms) if len(conditions) > 1 else []
    return {**report, "runs": runs, "cells": per_cell, "statistics": per_cell[0]["statistics"],
            "conditions_compared": compared}


def write_reports(report: dict[str, Any], out: Path) -> list[Path]:
    """sweep.json, sweep.md and the box plots of ``report`` into ``out``."""
    (out / "sweep.json").write_text(json.dumps(report, indent=2) + "\n")
    markdown = sweep_markdown(report)
    (out / "sweep.md").write_text(markdown)
    print(markdown)
    return write_box_plots(report, out)
