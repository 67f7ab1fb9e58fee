"""One self-contained HTML page of a recorded run (``report.html`` beside the report's figures).

Everything is inside the page: the figures as ``data:image/png;base64`` URIs, the style inline,
no script and nothing fetched from the network, so it opens from a file, a mail or an archive.
Sections (ids in ``SECTIONS``): the mission summary, the safety block, the paths (3-D and top
view), the formation error, separation and terrain clearance over time, the events of
/world/events, the plan's feasibility per plan (the planner's diagnosis) and the command line,
when the bag has it.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

SECTIONS = {
    "summary": "Mission summary",
    "safety": "Safety",
    "paths": "Paths",
    "formation": "Formation",
    "separation": "Separation and clearance",
    "events": "Events",
    "plans": "Plan feasibility",
    "command": "Command line",
}
FIGURES = {  # section: (figure file, caption), in page order
    "paths": (("paths_3d.png", "flown vs planned paths over the terrain"), ("paths_top.png", "top view")),
    "formation": (("formation_error.png", "formation error per UAV"),
                  ("relative_formation_error.png", "neighbour- and leader-relative errors")),
    "separation": (("separation.png", "minimum separation over UAV pairs"),
                   ("terrain_clearance.png", "minimum terrain clearance")),
    "plans": (("convergence.png", "planner convergence"), ("beta.png", "FO-VPPSO fractional order")),
}
SUMMARY_KEYS = ("scenario", "all_goals_reached", "arrivals", "collisions", "stop_reason", "sim_time_s",
                "total_flown_length_km", "min_uav_separation_m", "min_terrain_clearance_m",
                "min_obstacle_clearance_m", "formation_rms_error_m", "neighbour_relative_rms_m",
                "leader_relative_rms_m", "replans")
STYLE = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
         "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:.2em .6em;text-align:left}"
         "th{background:#eee}figure{margin:1em 0}img{max-width:100%}figcaption{color:#555;font-size:90%}"
         ".bad{color:#b00;font-weight:bold}")


def _value(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return html.escape(str(value))


def _table(rows: Sequence[Sequence[Any]], header: Sequence[str]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_value(cell)}</td>" for cell in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _figure(path: Path, caption: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _safety(safety: Mapping[str, Any]) -> str:
    if not safety:
        return "<p>No safety block (a run without the limits' monitor).</p>"
    limits = [(name, block.get("limit_m"), block.get("min_margin_m"), block.get("breaches"), block.get("time_below_s"))
              for name, block in safety.items() if name != "filter"]
    text = _table(limits, ("limit", "limit (m)", "minimum margin (m)", "breaches", "time below (s)"))
    flt = safety.get("filter")
    if flt:
        text += _table([(key, flt[key]) for key in ("agents_reporting", "commands", "changed", "changed_fraction",
                                                     "fallbacks", "largest_change_m_s2", "fallback_instants_s")
                        if key in flt], ("safety filter", "value"))
    return text


def _plans(plans: Sequence[Mapping[str, Any]]) -> str:
    rows = []
    for plan in plans:
        worst = "; ".join(f"UAV {uav}: " + (", ".join(f"{v['kind']} on leg {v['leg']} by {v['amount']:.4g}"
                                                      for v in violations[:2]) or "(no diagnosis recorded)")
                          for uav, violations in plan["infeasible"].items())
        rows.append((plan["plan_id"], plan.get("reason") or "—", plan["algorithm"],
                     f"{plan['feasible_uavs']}/{plan['uavs']}", worst or "—"))
    if not rows:
        return "<p>No plan recorded.</p>"
    return _table(rows, ("plan", "reason", "algorithm", "feasible UAVs", "infeasible UAVs"))


def _settings(record: Mapping[str, Any]) -> str:
    """The run's recorded settings (the bag's /world/run) as a table."""
    rows = list((record.get("settings") or {}).items())
    return _table(rows, ("setting", "value")) if rows else ""


def html_report(summary: Mapping[str, Any], figures: Path, events: Sequence[Mapping[str, Any]],
                command: str | None) -> str:
    """The page (module docstring) of a report's ``summary`` (report.make_report's summary.json), the PNGs
    in the folder ``figures`` and the run's ``events`` (dicts: time_s, kind, uav_id, other_id, distance,
    threshold, constraint, leg)."""
    parts = {
        "summary": _table([(key, summary[key]) for key in SUMMARY_KEYS if key in summary], ("quantity", "value")),
        "safety": _safety(summary.get("safety") or {}),
        "events": _table([(e["time_s"], e["kind"], e["uav_id"], e["other_id"], e["distance"], e["threshold"],
                           e.get("constraint", ""), e.get("leg", "")) for e in events],
                         ("t (s)", "kind", "UAV", "other", "distance (m)", "limit (m)", "constraint", "leg"))
        if events else "<p>No events (no breach, collision, goal or plan event was published).</p>",
        "plans": _plans(summary.get("plans") or []),
        "command": (f"<pre>{html.escape(command)}</pre>" if command else "<p>Not recorded in this bag.</p>")
        + _settings(summary.get("run_record") or {}),
    }
    body = []
    for key, title in SECTIONS.items():
        shown = [_figure(figures / name, caption) for name, caption in FIGURES.get(key, ())
                 if (figures / name).is_file()]
        text = parts.get(key, "") + "".join(shown)
        body.append(f'<section id="{key}"><h2>{html.escape(title)}</h2>{text or "<p>Nothing recorded.</p>"}</section>')
    name = html.escape(str(summary.get("scenario", "run")))
    verdict = "all UAVs at their goals" if summary.get("all_goals_reached") else "not every UAV at its goal"
    flag = "" if summary.get("all_goals_reached") and not summary.get("collisions") else ' class="bad"'
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>Run report: {name}</title>'
            f"<style>{STYLE}</style></head><body><h1>Run report: {name}</h1>"
            f"<p{flag}>{html.escape(verdict)}; {_value(summary.get('collisions', 0))} collided UAVs; "
            f"bag {html.escape(str(summary.get('bag', '')))}</p>{''.join(body)}</body></html>\n")
