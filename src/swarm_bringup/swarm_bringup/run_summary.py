"""A run's summary.json: what makes a run a success, how it is written and printed (launcher and monitor node)."""

from __future__ import annotations

import json
from pathlib import Path

REFUSED = "plan refused (infeasible UAVs; --allow-infeasible flies it)"  # the stop reason of a refused plan


def mission_succeeded(summary: dict) -> bool:
    """Every UAV reached its goal and none collided."""
    return bool(summary.get("all_goals_reached")) and not any(summary.get("collided", {}).values())


def write_summary(summary: dict, path: Path) -> None:
    """Write summary.json, print the summary table and where it went."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=2))
    print_summary(summary)
    print(f"swarm run: summary written to {path}")


def print_summary(summary: dict) -> None:
    """The end-of-run table on stdout."""
    def fmt(value: object, unit: str = "", scale: float = 1.0) -> str:
        return "n/a" if value is None else f"{value * scale:.1f}{unit}" if isinstance(value, float) else str(value)

    reached = summary.get("goals_reached", {})
    print("\nrun summary")
    print(f"  stop reason            {summary.get('stop_reason')}")
    print(f"  goals reached          {sum(reached.values())}/{len(reached)}")
    print("  arrival times (s)      " + " ".join(
        f"{k}:{fmt(v)}" for k, v in summary.get("arrival_time_s", {}).items()))
    print(f"  flown length           {fmt(summary.get('total_flown_length_km'), ' km')}")
    print(f"  min UAV separation     {fmt(summary.get('min_uav_separation_m'), ' m')}")
    print(f"  min terrain clearance  {fmt(summary.get('min_terrain_clearance_m'), ' m')}")
    print(f"  min obstacle clearance {fmt(summary.get('min_obstacle_clearance_m'), ' m')}")
    print(f"  formation RMS error    {fmt(summary.get('formation_rms_error_m'), ' m')} to the planned slots; "
          f"relative: {fmt(summary.get('neighbour_relative_rms_m'), ' m')} between neighbours, "
          f"{fmt(summary.get('leader_relative_rms_m'), ' m')} to the leader")
    print(f"  replans                {summary.get('replans')}")
    print(f"  sim / wall time        {fmt(summary.get('sim_time_s'), ' s')} / {fmt(summary.get('wall_time_s'), ' s')}"
          f"  (real-time factor {fmt(summary.get('real_time_factor'))} of {summary.get('requested_real_time_factor')})")
    period = summary.get("control_period_s")
    print(f"  stepping               {summary.get('stepping')}" + (f", control period {period:g} s" if period else ""))
    safety = summary.get("safety") or {}
    if safety:
        breaches = {name: block["breaches"] for name, block in safety.items() if name != "filter" and block["breaches"]}
        flt = safety.get("filter") or {}
        changed = flt.get("changed_fraction")
        print("  safety                 " + (", ".join(f"{n}: {c} breaches" for n, c in breaches.items())
                                             or "no limit breached") + "; filter: "
              + (f"{100 * changed:.2f} % of {flt['commands']} commands changed, {flt['fallbacks']} fallbacks"
                 if changed is not None else "off"))
    if summary.get("logs"):
        print(f"  logs                   {summary['logs']}")
    if summary.get("bag"):
        print(f"  bag                    {summary['bag']}  (report: ./scripts/swarm report {summary['bag']})")
