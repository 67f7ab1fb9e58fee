"""End-to-end runs through real processes (world_sim, planner, agents, recorder) with asserted
outcomes: goals reached, separation kept, no terrain/obstacle collision, formation bounded,
clean shutdown, and a bag that decodes with every expected topic."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO

pytestmark = [pytest.mark.ros, pytest.mark.slow]

FORMATION_RMS_BOUND = 400.0  # m, stated bound on the formation RMS error of a full mission


# Whole missions in lockstep with a 0.4 s control period (the old free-mode period at 20x): the
# 0.1 s default is covered by the reproducibility tests (test_lockstep.py) and the README's demo.
MISSION_CONTROL_PERIOD = "0.4"


def swarm_run(tmp_path: Path, *args: str, timeout: float = 600.0) -> tuple[int, dict, str]:
    out = tmp_path / "run"
    command = [sys.executable, "-m", "swarm_bringup.launcher", "run", *args,
               "--control-period", MISSION_CONTROL_PERIOD]
    if "--record" not in args:
        command += ["--out", str(out)]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=timeout)
    summary_dir = Path(args[args.index("--record") + 1]) if "--record" in args else out
    summary_path = summary_dir / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    return result.returncode, summary, result.stdout + result.stderr


def assert_mission_ok(code: int, summary: dict, output: str, scenario_file: str) -> None:
    from world_sim.scenario import load_scenario

    scenario = load_scenario(REPO / scenario_file)
    assert code == 0, output[-3000:]
    assert summary["all_goals_reached"], summary["goals_reached"]
    assert not any(summary["collided"].values())
    assert summary["min_uav_separation_m"] >= scenario.safety.uav
    assert summary["min_terrain_clearance_m"] >= scenario.safety.terrain
    if summary["min_obstacle_clearance_m"] is not None:
        assert summary["min_obstacle_clearance_m"] >= scenario.safety.obstacle
    assert set(summary["process_exit_codes"].values()) == {0}, summary["process_exit_codes"]


def test_skeleton_straight_planner_double_integrator_through_a_discovery_server(tmp_path):
    """Walking skeleton: straight baseline plan, double integrator, every UAV arrives; every node a
    client of a Fast DDS Discovery Server, the recorder a super client that still sees every topic."""
    from rosbags.highlevel import AnyReader

    record = tmp_path / "rec"
    code, summary, output = swarm_run(tmp_path, "config/scenario1.yaml", "--algorithm", "straight",
                                      "--model", "double_integrator", "--rtf", "40", "--discovery-server",
                                      "--record", str(record))
    assert code == 0, output[-3000:]
    assert summary["all_goals_reached"] and summary["stop_reason"] == "all UAVs arrived"
    assert summary["discovery"] == "server" and "discovery server 127.0.0.1:" in output
    assert set(summary["process_exit_codes"].values()) == {0}, (summary["process_exit_codes"], output[-3000:])
    with AnyReader([record / "bag"]) as reader:
        topics = {connection.topic for connection in reader.connections}
    assert {f"/uav{i}/{kind}" for i in range(9) for kind in ("state", "cmd_accel", "formation_status")} <= topics


def test_scenario1_fovppso_fixed_wing_recorded(tmp_path):
    """Paper scenario 1 with FO-VPPSO and the fixed-wing model, recorded; the bag decodes."""
    from rosbags.highlevel import AnyReader

    from swarm_analysis.report import make_report, read_bag
    from swarm_bringup.recorder_node import swarm_typestore

    record = tmp_path / "rec"
    code, summary, output = swarm_run(tmp_path, "config/scenario1.yaml", "--rtf", "20", "--record", str(record))
    assert_mission_ok(code, summary, output, "config/scenario1.yaml")
    assert summary["formation_rms_error_m"] < FORMATION_RMS_BOUND
    # on a pipe: a plain status line every 30 simulated s, no control characters; the end says where things are
    lines = re.findall(r"^swarm run: t=(\d+\.\d) s \| arrived (\d)/9 \| speed .* \| ETA .*$", output, re.M)
    assert len(lines) >= int(summary["sim_time_s"] // 30) - 1
    assert 30.0 <= float(lines[0][0]) < 34.0  # at the monitor's next check after 30 s
    assert "\r" not in output and "\x1b" not in output
    assert f"  bag                    {(record / 'bag').resolve()}" in output and "  logs  " in output
    contents = read_bag(record / "bag")
    assert contents.run_record["command"].startswith("swarm run config/scenario1.yaml --rtf 20 --record")
    counts = contents.topic_counts
    for topic in ["/clock", "/swarm/plan", "/swarm/planner_progress", "/world/scenario", "/world/obstacles",
                  "/world/markers_static"] + [f"/uav{i}/{kind}" for i in range(9)
                                              for kind in ("state", "odom", "path", "cmd_accel", "formation_status")]:
        assert counts.get(topic, 0) > 0, topic
    assert counts.get("/diagnostics", 0) > 0.5 * summary["sim_time_s"]  # the world's health every simulated second
    with AnyReader([record / "bag"], default_typestore=swarm_typestore()) as reader:
        last = [reader.deserialize(raw, c.msgtype) for c, _, raw in
                reader.messages(connections=[c for c in reader.connections if c.topic == "/diagnostics"])][-1]
    health = {status.name: status for status in last.status}
    assert set(health) == {f"world_sim: uav{i}" for i in range(9)} | {"world_sim"}
    assert health["world_sim"].level == 0 and "arrived" in health["world_sim"].message  # OK: no breach, no collision
    sim_time = summary["sim_time_s"]
    assert counts["/uav0/state"] > 0.5 * sim_time / 0.4  # one state per world tick (0.4 s at 20x), most recorded
    assert counts["/swarm/planner_progress"] >= 9 * 30  # 150 iterations / stride 5 per UAV
    report_dir = make_report(record / "bag", tmp_path / "report")
    report = json.loads((report_dir / "summary.json").read_text())
    assert report["all_goals_reached"] and report["min_uav_separation_m"] == pytest.approx(
        summary["min_uav_separation_m"], rel=0.05)
    assert {p.name for p in report_dir.glob("*.png")} >= {"paths_3d.png", "formation_error.png",
                                                         "relative_formation_error.png", "separation.png",
                                                         "convergence.png"}
    page = (report_dir / "report.html").read_text()
    assert page.count('<img alt="') >= 7 and page.count("data:image/png;base64,") == page.count("<img")
    assert not re.search(r"https?://", page) and "goal reached" in page  # the events, from the bag
    assert "<pre>swarm run config/scenario1.yaml --rtf 20 --record" in page  # the command line, from the bag
    for metric in ("neighbour_relative_rms_m", "leader_relative_rms_m"):  # the bag's statuses = the live ones
        assert report[metric] == pytest.approx(summary[metric], rel=0.05), metric


def test_scenario2_replans_when_the_moving_obstacle_turns(tmp_path):
    """Paper scenario 2: static cylinders and the maneuvering obstacle; at least one replan."""
    code, summary, output = swarm_run(tmp_path, "config/scenario2.yaml", "--rtf", "10")  # room to replan
    assert_mission_ok(code, summary, output, "config/scenario2.yaml")
    assert summary["replans"] >= 1
    assert summary["formation_rms_error_m"] < FORMATION_RMS_BOUND


def test_thirty_uavs_in_agent_groups(tmp_path):
    """A 30-UAV swarm with 10 agents per process completes."""
    scenario = REPO / "tests" / "data" / "swarm30.yaml"
    formation = REPO / "tests" / "data" / "formation30.yaml"
    code, summary, output = swarm_run(tmp_path, str(scenario), "--formation", str(formation), "--rtf", "10",
                                      "--agents-per-process", "10", "--model", "double_integrator",
                                      "--algorithm", "straight")
    assert code == 0, output[-3000:]
    assert summary["all_goals_reached"] and len(summary["goals_reached"]) == 30
    assert summary["agents_per_process"] == 10 and summary["agent_topics"] == "swarm"


def test_a_hundred_uavs_fly_a_short_lockstep_run_in_agent_groups(tmp_path):
    """Smoke test at scale: a generated 100-UAV swarm, 4 batched agent processes of 25, a derived
    formation, 2 s of lockstep flight at the 0.1 s control period: every control instant answered
    by all 100 agents, clean exit, no collision."""
    scenario = tmp_path / "swarm100.yaml"
    subprocess.run([sys.executable, "-m", "swarm_analysis.scenario_generator", "--uavs", "100", "--seed", "0",
                    "--size", "16", "--out", str(scenario)], cwd=REPO, check=True, capture_output=True, timeout=120)
    out = tmp_path / "run"
    result = subprocess.run([sys.executable, "-m", "swarm_bringup.launcher", "run", str(scenario),
                             "--algorithm", "straight", "--allow-infeasible", "--model", "double_integrator",
                             "--agents-per-process", "25",
                             "--timeout", "2", "--out", str(out)], cwd=REPO, capture_output=True, text=True,
                            timeout=600)
    summary = json.loads((out / "summary.json").read_text())
    output = result.stdout + result.stderr
    assert summary["stop_reason"] == "simulated-time timeout" and summary["samples"] == 21, output[-3000:]
    assert (summary["agents_per_process"], summary["agent_topics"]) == (25, "swarm")
    assert set(summary["process_exit_codes"]) == {"world_sim", "planner", "agents0-24", "agents25-49",
                                                  "agents50-74", "agents75-99"}
    assert set(summary["process_exit_codes"].values()) == {0}, (summary["process_exit_codes"], output[-3000:])
    assert not any(summary["collided"].values()) and len(summary["collided"]) == 100
    assert "silent" not in (out / "logs" / "world_sim.log").read_text()  # no agent missed an instant


def test_late_joiner_receives_the_plan_and_replan_service_answers(tmp_path):
    """A subscriber that starts after the plan was published still gets it (transient local), and
    the /swarm/replan service answers."""
    import time

    import rclpy
    from std_srvs.srv import Trigger

    import swarm_topics as topics
    from swarm_msgs.msg import SwarmPlan

    planner = subprocess.Popen(
        [sys.executable, "-m", "swarm_planner.planner_node", "--ros-args", "-p",  # free: replans at once
         f"scenario:={REPO / 'config/scenario1.yaml'}", "-p", "algorithm:=straight", "-p", "stepping:=free"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        time.sleep(8.0)  # the plan is out long before we subscribe
        rclpy.init()
        node = rclpy.create_node("late_joiner")
        plans = []
        node.create_subscription(SwarmPlan, topics.PLAN, plans.append, topics.PLAN_QOS)
        deadline = time.monotonic() + 20.0
        while not plans and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        client = node.create_client(Trigger, topics.REPLAN_SERVICE)
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(Trigger.Request())
        rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
        reply = future.result()
        node.destroy_node()
        rclpy.try_shutdown()
    finally:
        planner.send_signal(2)
        output = planner.communicate(timeout=20)[0]
    assert plans, output
    assert plans[0].algorithm == "straight" and len(plans[0].paths) == 9
    assert reply.success and "replan queued" in reply.message
    assert "replan (service) skipped: no recent state" in output  # nothing flies: nothing to replan from
    assert planner.returncode == 0, output


def test_scenario1_completes_with_20_percent_loss_and_extra_delay(tmp_path):
    """Degraded links (20 % seeded loss + 0.2 s extra delay on every neighbour link): still completes."""
    code, summary, output = swarm_run(tmp_path, "config/scenario1.yaml", "--rtf", "20",
                                      "--set", "agent:loss_probability:=0.2", "--set", "agent:extra_delay:=0.2")
    assert_mission_ok(code, summary, output, "config/scenario1.yaml")
    assert summary["formation_rms_error_m"] < FORMATION_RMS_BOUND
