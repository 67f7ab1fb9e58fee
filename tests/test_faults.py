"""Process faults injected into a running swarm (real processes, scenario 1, straight baseline
planner, double integrator so that the run is short):

1. an agent is killed: the world drops its stale command (the UAV holds), its graph neighbours
   stop counting it, everyone else keeps flying; restarted, it rejoins and commands again;
2. the planner is killed: the agents continue on the last plan; restarted, it sees the UAVs
   airborne and republishes a plan from their current states;
3. the world is killed: the agents notice the missing states and hold (no commands, status
   HOLDING); restarted from its checkpoint, it resumes the run and the agents resume;
and the mission still completes with every UAV at its goal.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time

import numpy as np
import pytest
from conftest import REPO
from run_processes import command, describe, specs

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SCENARIO = REPO / "config" / "scenario1.yaml"
HOLDING, ARRIVED = 2, 3


class Swarm:
    """The swarm's processes, started individually so that single ones can be killed."""

    def __init__(self, tmp_path, checkpoint) -> None:
        self.tmp_path, self.checkpoint = tmp_path, checkpoint
        self.processes: dict[str, subprocess.Popen] = {}
        self.commands = self._commands()

    def _commands(self) -> dict[str, list[str]]:
        """The run's processes (world, planner, 9 agents; no monitor: the world waits for nobody)."""
        description = describe(SCENARIO, self.tmp_path / "run", "--rtf", "15", "--control-period", "0.4",
                               "--model", "double_integrator", "--algorithm", "straight",
                               "--set", f"world_sim:checkpoint:={self.checkpoint}",
                               "--set", "world_sim:checkpoint_period:=0.5",
                               "--set", 'world_sim:start_after_subscribers:=[""]')
        return {name: command(spec) for name, spec in specs(description, monitor=False).items()}

    def start(self, name: str) -> None:
        log = open(self.tmp_path / f"{name}.log", "a")
        self.processes[name] = subprocess.Popen(self.commands[name], cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
        log.close()

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        process = self.processes.pop(name)
        process.send_signal(sig)
        process.wait(timeout=20)

    def log(self, name: str) -> str:
        return (self.tmp_path / f"{name}.log").read_text(errors="replace")[-3000:]

    def stop(self) -> dict[str, int]:
        for process in self.processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        codes = {}
        for name, process in self.processes.items():
            try:
                codes[name] = process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                process.kill()
                codes[name] = process.wait()
        return codes


class Watcher:
    """In-test ROS node: latest state, status and plan of every UAV."""

    def __init__(self) -> None:
        import rclpy

        import swarm_topics as topics
        from swarm_msgs.msg import FormationStatus, SwarmPlan, UavState

        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node("fault_watcher")
        self.states: dict[int, object] = {}
        self.tracks: dict[int, list[tuple[float, float, float]]] = {uav: [] for uav in range(9)}
        self.status: dict[int, object] = {}
        self.plans: list[tuple[float, object]] = []
        for uav in range(9):
            self.node.create_subscription(UavState, topics.uav_state(uav), self._state, topics.TELEMETRY_QOS)
            self.node.create_subscription(FormationStatus, topics.uav_formation_status(uav), self._status,
                                          topics.TELEMETRY_QOS)
        self.node.create_subscription(SwarmPlan, topics.PLAN, lambda m: self.plans.append((self.sim_time, m)),
                                      topics.PLAN_QOS)

    def _state(self, msg) -> None:
        self.states[msg.uav_id] = msg
        self.tracks[msg.uav_id].append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                                        msg.position.x, msg.position.y))

    def position_at(self, uav: int, stamp: float) -> np.ndarray:
        """Horizontal position of ``uav`` in its received state stamped nearest to ``stamp``."""
        track = np.array(self.tracks[uav])
        return track[np.argmin(np.abs(track[:, 0] - stamp)), 1:]

    def _status(self, msg) -> None:
        self.status[msg.uav_id] = msg

    @property
    def sim_time(self) -> float:
        return max((s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in self.states.values()), default=0.0)

    def wait_for(self, condition, timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.rclpy.spin_once(self.node, timeout_sec=0.05)
            if condition():
                return
        raise AssertionError(f"timed out waiting for: {what} (sim t={self.sim_time:.1f} s)")

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def test_agent_planner_and_world_faults_are_survived(tmp_path):
    checkpoint = tmp_path / "world.npz"
    swarm = Swarm(tmp_path, checkpoint)
    watcher = Watcher()
    try:
        for name in ["world_sim", "planner", *[f"agent{i}" for i in range(9)]]:
            swarm.start(name)
        watcher.wait_for(lambda: watcher.sim_time > 60.0, 90.0, "the mission to start")

        # 1. agent 3 dies: its UAV holds, its neighbours (1 and 5) stop hearing it, the rest fly on
        swarm.kill("agent3")
        killed_at = watcher.sim_time
        watcher.wait_for(lambda: watcher.states[3].mode == HOLDING, 30.0, "UAV 3 to hold without its agent")
        watcher.wait_for(lambda: watcher.sim_time > killed_at + 10.0 and all(
            3 not in watcher.status[n].neighbours_heard for n in (1, 5)), 30.0, "neighbours 1 and 5 to drop UAV 3")
        watcher.wait_for(lambda: all(watcher.states[i].mode == 1 for i in range(9) if i != 3), 15.0,
                         "the other UAVs to fly on under formation control")  # a tick of HOLD under load recovers
        swarm.start("agent3")
        watcher.wait_for(lambda: watcher.states[3].mode == 1 and 3 in watcher.status[1].neighbours_heard, 40.0,
                         "the restarted agent 3 to command and be heard again")

        # 2. the planner dies: the agents fly on; restarted, it plans from the current states
        plans_before = len(watcher.plans)
        swarm.kill("planner")
        positions = np.array([[watcher.states[i].position.x, watcher.states[i].position.y] for i in range(9)])
        watcher.wait_for(lambda: all(np.hypot(watcher.states[i].position.x - positions[i, 0],
                                              watcher.states[i].position.y - positions[i, 1]) > 200.0
                                     for i in range(9)), 30.0, "the UAVs to keep flying without a planner")
        swarm.start("planner")
        watcher.wait_for(lambda: len(watcher.plans) > plans_before, 60.0, "a plan from the restarted planner")
        _, plan = watcher.plans[-1]  # received after DDS discovery of the new planner: seconds late under load
        departure = plan.paths[0].poses[0].header.stamp.sec + plan.paths[0].poses[0].header.stamp.nanosec * 1e-9
        first = np.array([[p.poses[0].pose.position.x, p.poses[0].pose.position.y] for p in plan.paths])
        flown = np.array([watcher.position_at(i, departure) for i in plan.uav_ids])
        assert departure > 60.0 and np.all(np.hypot(*(first - flown).T) < 500.0), (departure, first, flown)

        # 3. the world dies: the agents hold; restarted from its checkpoint, the run resumes
        swarm.kill("world_sim")
        stopped_at = watcher.sim_time
        watcher.wait_for(lambda: all(watcher.status[i].mode == HOLDING for i in range(9)), 30.0,
                         "every agent to hold without states")
        swarm.start("world_sim")
        watcher.wait_for(lambda: watcher.sim_time > stopped_at + 20.0, 60.0, "the world to resume from its checkpoint")
        assert "resumed from checkpoint" in swarm.log("world_sim")
        watcher.wait_for(lambda: all(watcher.status[i].mode != HOLDING for i in range(9)), 30.0,
                         "the agents to resume")

        watcher.wait_for(lambda: all(watcher.states[i].mode == ARRIVED for i in range(9)), 180.0,
                         "every UAV to reach its goal")
    except AssertionError as error:
        raise AssertionError(f"{error}\nplanner log:\n{swarm.log('planner')}\nworld log:\n{swarm.log('world_sim')}"
                             ) from None
    finally:
        watcher.close()
        codes = swarm.stop()
    assert set(codes.values()) == {0}, codes
    assert os.path.exists(checkpoint)
