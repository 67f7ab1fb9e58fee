"""The run report's HTML page (swarm_analysis.report_html): every section, every figure embedded, nothing fetched."""

from __future__ import annotations

import base64
import re

import numpy as np
from matplotlib.figure import Figure

from swarm_analysis.figures import save_figure
from swarm_analysis.report_html import FIGURES, SECTIONS, html_report

SUMMARY = {
    "scenario": "<script>alert(1)</script> scenario", "all_goals_reached": False, "collisions": 1, "arrivals": 8,
    "stop_reason": "all UAVs done (collisions)", "min_uav_separation_m": 432.25, "bag": "/runs/x/bag",
    "safety": {"separation": {"limit_m": 500.0, "min_margin_m": -67.75, "breaches": 1, "time_below_s": 3.5},
               "filter": {"agents_reporting": 9, "commands": 1000, "changed": 12, "changed_fraction": 0.012,
                          "fallbacks": 2, "largest_change_m_s2": 9.8, "fallback_instants_s": [17.0, 17.1]}},
    "plans": [{"plan_id": 0, "algorithm": "fovppso", "feasible_uavs": 8, "uavs": 9,
               "infeasible": {"4": [{"kind": "terrain", "leg": 2, "amount": 140.0, "other": -1}]}}],
}
EVENTS = [{"time_s": 0.0, "kind": "plan infeasible", "uav_id": 4, "other_id": -1, "distance": 140.0,
           "threshold": 50.0, "constraint": "terrain", "leg": 2},
          {"time_s": 88.5, "kind": "separation", "uav_id": 2, "other_id": 3, "distance": 432.25, "threshold": 500.0,
           "constraint": "", "leg": -1}]


def write_figures(folder, names):
    for name in names:
        fig = Figure(figsize=(2, 1.5))
        fig.add_subplot().plot(np.arange(3))
        save_figure(fig, folder / name)


def test_the_page_has_every_section_and_embeds_every_figure(tmp_path):
    names = [name for figures in FIGURES.values() for name, _ in figures]
    write_figures(tmp_path, names)
    page = html_report(SUMMARY, tmp_path, EVENTS, "./scripts/swarm run config/scenario2.yaml --seed 3")
    for key, title in SECTIONS.items():
        assert f'<section id="{key}"><h2>{title}</h2>' in page
    sources = re.findall(r'<img [^>]*src="([^"]+)"', page)
    assert len(sources) == len(names)
    for source in sources:
        assert source.startswith("data:image/png;base64,")
        assert base64.b64decode(source.split(",", 1)[1]).startswith(b"\x89PNG\r\n\x1a\n")
    assert not re.search(r"https?://", page) and "<script" not in page and "<link" not in page
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page  # the scenario name escaped
    assert "UAV 4: terrain on leg 2 by 140" in page and "8/9" in page  # the plan's diagnosis
    assert "<td>88.5</td><td>separation</td><td>2</td><td>3</td>" in page  # an event row
    assert "<td>fallbacks</td><td>2</td>" in page and "--seed 3" in page
    assert 'class="bad"' in page  # a run with a collision is flagged


def test_a_run_without_figures_events_or_command_still_reads(tmp_path):
    page = html_report({"scenario": "s", "all_goals_reached": True, "collisions": 0}, tmp_path, [], None)
    assert page.count("<section id=") == len(SECTIONS) and "<img" not in page
    assert "No events" in page and "Not recorded in this bag." in page and 'class="bad"' not in page
