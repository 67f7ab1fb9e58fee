"""planner node: plans the swarm with the configured optimizer, publishes the plan, streams the
optimizer's progress and replans when the moving obstacle's observed motion threatens the plan
or when asked on /swarm/replan (std_srvs/Trigger).

Planning runs in a child process (planning_process), driven from a worker thread, so that states,
obstacles and service calls keep being served and a plan takes its offline time.
A threat replans only the threatened UAVs; the others keep their paths, which the replanned ones
avoid like higher-priority UAVs. A replan departs from where the current plan puts each replanned
UAV at the departure time t0; the agents re-anchor on the new path from their actual position.

``stepping: lockstep`` (default): nothing depends on wall time. Threat checks run on the obstacle
observations (every ``threat_check_period`` of their stamps), each observation is answered on
/swarm/planner_sync, and a replan requested at observation t_r departs at
t0 = t_r + ``replan_latency`` (simulated s; at most half the time left until the predicted
violation, at least 5 s): it is announced in the answer, stamped t0, and the world does not fly
past t0 before it is out. ``stepping: free``: checks run on the state stream and t0 = now + the
expected planning delay in simulated time (measured sim/wall rate x the expected planning wall
time x ``replan_lead_factor``, at most half the time left until the violation, within [5, 120] s).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import dataclass, replace

import numpy as np
import rclpy
from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_srvs.srv import Trigger

import swarm_topics as topics
from swarm_msgs.msg import ObstacleSet, PlannerProgress, PlannerSync, SwarmState, UavState
from swarm_msgs.msg import SwarmPlan as SwarmPlanMsg
from swarm_planner.mission import TimedPath
from swarm_planner.optim import METHODS, parse_options
from swarm_planner.plan_messages import plan_to_msg
from swarm_planner.planner_parameters import declare_planner_parameters, parameter_error
from swarm_planner.planning_process import PlanningProcess
from swarm_planner.threat import threatened_uavs
from swarm_topics.swarm_states import unpack_swarm_state
from world_sim.messages import seconds_of, time_msg
from world_sim.obstacles import DynamicObstacles
from world_sim.scenario import Scenario, ScenarioError, load_scenario

STATE_TIMEOUT = 5.0  # s of simulated time after which a UAV's state is not used for replanning
MIN_REPLAN_LEAD, MAX_REPLAN_LEAD = 5.0, 120.0  # s, bounds of the simulated time a replan starts ahead


@dataclass(frozen=True)
class HeardState:
    """The last state heard of one UAV (from /swarm/states)."""

    stamp: float  # s, simulated
    position: np.ndarray  # (3,) m
    velocity: np.ndarray  # (3,) m/s
    mode: int  # UavState.MODE_*


class PlannerNode(Node):
    """Thin ROS wrapper around swarm_planner.mission.plan_swarm."""

    def __init__(self) -> None:
        super().__init__("planner")
        declare_planner_parameters(self)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.lockstep = self.get_parameter("stepping").value == "lockstep"
        if self.get_parameter("stepping").value not in ("lockstep", "free"):
            raise ValueError("parameter stepping: must be lockstep or free, got "
                             f"{self.get_parameter('stepping').value!r}")

        self.scenario = load_scenario(self.get_parameter("scenario").value)
        margin = float(self.get_parameter("safety_margin").value)
        if not (math.isfinite(margin) and margin >= 0):
            raise ValueError(f"parameter safety_margin: must be a finite number >= 0, got {margin}")
        self.planning_scenario = replace(self.scenario, safety=replace(
            self.scenario.safety, uav=self.scenario.safety.uav + margin,
            obstacle=self.scenario.safety.obstacle + margin))
        self.ids = [int(uav_id) for uav_id in self.scenario.uav_ids]
        self.states: dict[int, HeardState] = {}
        self.observed_obstacles: DynamicObstacles | None = None
        self.plan_id = 0
        self.current_plan = None
        self.current_msg: SwarmPlanMsg | None = None
        self.last_plan_wall = 1.0
        self.last_threat_replan = -math.inf
        self.threat_time = math.inf  # earliest predicted violation of the current threat
        self.next_threat_check = 0.0
        self._rate_probe: tuple[float, float] | None = None
        self.sim_rate = 1.0
        self._jobs: list[str] = []
        self._jobs_ready = threading.Condition()
        self._busy = False
        self._stopping = False
        self._sync_lock = threading.Lock()
        self.pending: tuple[int, float] | None = None  # lockstep: (plan_id, departure t0) being computed
        self.published_plan_id = -1
        self.last_observation = -math.inf
        self.replan_requested = False
        if self.lockstep:  # the first check after the start, whenever the plan was ready
            self.next_threat_check = float(self._param("threat_check_period"))

        self.published = topics.PublishCounts()
        self.plan_pub = self.create_publisher(SwarmPlanMsg, topics.PLAN, topics.PLAN_QOS)
        # no QoS-event handlers on the N path publishers (a subscriber with incompatible QoS still warns on its
        # side): each handler is in the wait set SingleThreadedExecutor rebuilds per wake-up, and with 100 UAVs
        # that rebuild was most of the planner's CPU (py-spy), woken by /clock at every control instant
        quiet = PublisherEventCallbacks(use_default_callbacks=False)
        self.path_pubs = {i: self.create_publisher(Path, topics.uav_path(i), topics.PLAN_QOS, event_callbacks=quiet)
                          for i in self.ids}
        self.progress_pub = self.create_publisher(PlannerProgress, topics.PLANNER_PROGRESS, topics.PROGRESS_QOS)
        self.sync_pub = self.create_publisher(PlannerSync, topics.PLANNER_SYNC, topics.CONTROL_QOS)
        # best effort: the states only guard free-mode replans and detect a mid-run restart (dropped in
        # lockstep once the first plan is out: they would cost a callback per control instant)
        self.state_subscriptions = [
            self.create_subscription(SwarmState, topics.SWARM_STATES, self._on_swarm_state, topics.TELEMETRY_QOS)]
        self.create_subscription(ObstacleSet, topics.OBSTACLES, self._on_obstacles, topics.CONTROL_QOS)
        self.create_service(Trigger, topics.REPLAN_SERVICE, self._on_replan_request)
        self.planning = PlanningProcess()
        self.worker = threading.Thread(target=self._work, name="planner-worker", daemon=True)
        self.worker.start()
        self._submit("initial")

    # parameters
    def _on_set_parameters(self, params: list) -> SetParametersResult:
        for param in params:
            reason = parameter_error(param.name, param.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _param(self, name: str):
        return self.get_parameter(name).value

    # inputs
    def _on_swarm_state(self, msg: SwarmState) -> None:
        try:
            states = unpack_swarm_state(msg)
        except ValueError as error:
            self.get_logger().warn(f"dropped a swarm state ({error})", throttle_duration_sec=5.0)
            return
        now_sim, now_wall = seconds_of(msg.header.stamp), time.monotonic()
        finite = np.isfinite(states.positions).all(axis=1) & np.isfinite(states.velocities).all(axis=1)
        known = np.isin(states.uav_ids, self.ids)
        if not (finite & known).all():
            self.get_logger().warn("dropped malformed states (non-finite or unknown UAV)", throttle_duration_sec=5.0)
        for row in np.flatnonzero(finite & known):
            self.states[int(states.uav_ids[row])] = HeardState(now_sim, states.positions[row].copy(),
                                                               states.velocities[row].copy(), int(states.modes[row]))
        if self._rate_probe is None:
            self._rate_probe = (now_sim, now_wall)
        elif now_wall - self._rate_probe[1] > 2.0:
            sim0, wall0 = self._rate_probe
            self.sim_rate = max((now_sim - sim0) / (now_wall - wall0), 1e-3)
            self._rate_probe = (now_sim, now_wall)
        if not self.lockstep and self.ids[0] in self.states and now_sim >= self.next_threat_check:
            self.next_threat_check = now_sim + float(self._param("threat_check_period"))
            self._check_threat(now_sim)

    def _on_obstacles(self, msg: ObstacleSet) -> None:
        stamp = seconds_of(msg.header.stamp)
        obstacles = msg.dynamic_obstacles
        radii = np.array([o.radius for o in obstacles])
        positions = np.array([[o.position.x, o.position.y] for o in obstacles]).reshape(-1, 2)
        velocities = np.array([[o.velocity.x, o.velocity.y] for o in obstacles]).reshape(-1, 2)
        if not (np.all(np.isfinite(positions)) and np.all(np.isfinite(velocities)) and np.all(radii > 0)):
            self.get_logger().warn("dropped a malformed obstacle message", throttle_duration_sec=5.0)
        elif obstacles:
            self.observed_obstacles = DynamicObstacles.from_observation(positions, velocities, radii, stamp)
        if self.lockstep:
            self._answer_observation(msg, stamp)
            if self.current_plan is not None and self.state_subscriptions:
                for subscription in self.state_subscriptions:
                    self.destroy_subscription(subscription)
                self.state_subscriptions = []

    def _answer_observation(self, msg: ObstacleSet, stamp: float) -> None:
        """Lockstep: threat check at this observation (if one is due) and the answer to the world."""
        if stamp > self.last_observation:  # (the start-up heartbeat repeats t = 0, where nothing is checked)
            self.last_observation = stamp
            if stamp >= self.next_threat_check and self.current_plan is not None:
                self.next_threat_check = stamp + float(self._param("threat_check_period"))
                self._check_threat(stamp)
            if self.replan_requested and self.pending is None and self.current_plan is not None:
                self.replan_requested = False
                self._announce("service", None, stamp, math.inf)
        self._publish_sync(msg.header.stamp)

    def _publish_sync(self, stamp) -> None:
        with self._sync_lock:
            sync = PlannerSync(plan_id=max(self.published_plan_id, 0), replan_pending=self.pending is not None)
            if self.pending is not None:
                sync.pending_plan_id, departure = self.pending
                sync.effective_time = time_msg(departure)
            sync.header.stamp = stamp
            self.sync_pub.publish(sync)

    def _announce(self, reason: str, uav_ids: list[int] | None, now: float, threat_time: float) -> None:
        """Lockstep: decide a replan now, departing at now + replan_latency (see the module docstring)."""
        lead = min(float(self._param("replan_latency")), 0.5 * (threat_time - now))
        departure = now + max(lead, MIN_REPLAN_LEAD)
        with self._sync_lock:
            self.pending = (self.published_plan_id + 1, departure)
        self._submit(reason, uav_ids, departure, self.observed_obstacles)

    def _on_replan_request(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.current_plan is None and self._busy:
            response.success, response.message = False, "the initial plan is still being computed"
            return response
        if self.lockstep:  # decided at the next obstacle observation, so that the run stays reproducible
            self.replan_requested = True
        else:
            self._submit("service", None)
        response.success = True
        response.message = f"replan queued (next plan_id {self.plan_id + (0 if self.current_plan is None else 1)})"
        return response

    def _check_threat(self, now: float) -> None:
        busy = self.pending is not None if self.lockstep else self._busy
        if (self.current_plan is None or busy or self.observed_obstacles is None
                or not self._param("replan_on_threat")
                or now - self.last_threat_replan < float(self._param("min_replan_interval"))):
            return
        threatened, threat_time = threatened_uavs(self.current_plan, self.observed_obstacles, self.scenario, now)
        if threatened:
            self.last_threat_replan = now
            self.threat_time = threat_time
            self.get_logger().info(f"t={now:.1f} s: moving obstacle threatens UAVs {threatened} from "
                                   f"t={threat_time:.1f} s, replanning them")
            if self.lockstep:
                self._announce("threat", threatened, now, threat_time)
            else:
                self._submit("threat", threatened)

    # planning
    def _submit(self, reason: str, uav_ids: list[int] | None = None, departure: float | None = None,
                obstacles: DynamicObstacles | None = None) -> None:
        """Queue a (re)plan of ``uav_ids`` (None: every UAV); pending jobs are merged. Lockstep replans
        carry their departure time and the observation they were decided on."""
        with self._jobs_ready:
            self._jobs.append((reason, uav_ids, departure, obstacles))
            self._jobs_ready.notify()

    def _work(self) -> None:
        while True:
            with self._jobs_ready:
                while not self._jobs and not self._stopping:
                    self._jobs_ready.wait()
                if self._stopping:
                    return
                reason, _, departure, obstacles = self._jobs[-1]
                subsets = [job[1] for job in self._jobs]
                uav_ids = None if any(ids is None for ids in subsets) else sorted({i for ids in subsets for i in ids})
                self._jobs.clear()
                self._busy = True
            try:
                self._plan(reason, uav_ids, departure, obstacles)
            except Exception as error:  # a failed plan must not kill the node: report and keep the old plan
                if self._stopping or not rclpy.ok(context=self.context):
                    return  # the process is stopping: its planning child was ended or rclpy shut down
                self.get_logger().error(f"planning ({reason}) failed: {error!r}")
            finally:
                self._busy = False
                if rclpy.ok(context=self.context) and self.pending is not None \
                        and self.pending[0] > self.published_plan_id:
                    with self._sync_lock:  # announced but not delivered: tell the world not to wait
                        self.pending = None
                    self._publish_sync(time_msg(self.last_observation))

    def _replan_start(self, replanned: list[int]) -> float | None:
        """Departure time of a replan: now + the expected planning delay in simulated time, or None
        if the UAVs' states are missing or old (nobody to replan for)."""
        stamps = [self.states[i].stamp for i in self.ids if i in self.states]
        if len(stamps) < len(self.ids) or max(stamps) - min(stamps) > STATE_TIMEOUT:
            return None
        share = len(replanned) / len(self.ids) * float(self._param("replan_iterations")) / float(
            self._param("max_iterations"))
        expected_wall = self.last_plan_wall * share
        lead = self.sim_rate * expected_wall * float(self._param("replan_lead_factor"))
        now = max(stamps)
        lead = min(lead, MAX_REPLAN_LEAD, 0.5 * (self.threat_time - now))  # depart well before the threat
        return now + max(lead, MIN_REPLAN_LEAD)

    def _airborne(self) -> bool:
        """Whether the mission is already under way (this planner was restarted mid-run)."""
        deadline = time.monotonic() + float(self._param("startup_state_wait"))
        while time.monotonic() < deadline and len(self.states) < len(self.ids):
            time.sleep(0.1)
        return len(self.states) == len(self.ids) and all(
            state.stamp > 0 for state in self.states.values())

    def _takeover(self) -> tuple[Scenario, np.ndarray, float, list[TimedPath], list[int]] | None:
        """Plan inputs of a restarted planner: every UAV still flying, from its current state."""
        start_time = self._replan_start(self.ids)
        if start_time is None:
            return None
        states = [self.states[i] for i in self.ids]
        flying = [k for k, state in enumerate(states) if state.mode not in (UavState.MODE_ARRIVED,
                                                                           UavState.MODE_COLLIDED)]
        lead = start_time - max(state.stamp for state in states)
        starts = np.array([states[k].position + lead * states[k].velocity for k in flying]).reshape(-1, 3)
        parked = [TimedPath(np.repeat(self.scenario.goals[k:k + 1], 2, axis=0), np.array([0.0, 1e9]))
                  for k in range(len(states)) if k not in flying]
        scenario = replace(self.planning_scenario, uav_ids=self.scenario.uav_ids[flying], starts=starts,
                           goals=self.scenario.goals[flying])
        return scenario, starts, start_time, parked, [self.ids[k] for k in flying]

    def _plan(self, reason: str, uav_ids: list[int] | None, departure: float | None = None,
              observed: DynamicObstacles | None = None) -> None:
        """Plan every UAV (first plan) or re-plan ``uav_ids`` (None: all) from where the current plan
        puts them at the replan's departure time, avoiding the others' current paths. A planner
        started while the UAVs are airborne plans all of them from their current states."""
        previous = self.current_plan
        scenario, starts, start_time, others = self.planning_scenario, self.scenario.starts, 0.0, []
        current_paths = None  # replans start from the UAVs' current paths (warm start)
        replanned = list(self.ids) if previous is None or uav_ids is None else list(uav_ids)
        if previous is None and self._airborne():
            takeover = self._takeover()
            if takeover is None:
                self.get_logger().warn("restarted mid-run but the UAV states are inconsistent; not planning")
                return
            scenario, starts, start_time, others, replanned = takeover
            reason = "takeover"
            self.get_logger().info(f"UAVs already airborne: planning {replanned} from their current states")
        elif previous is not None:
            start_time = departure if departure is not None else self._replan_start(replanned)
            if start_time is None:
                self.get_logger().warn(f"replan ({reason}) skipped: no recent state of every UAV")
                return
            planned_ids = [uav.uav_id for uav in previous.uavs]
            timed = [TimedPath(uav.waypoints, uav.times) for uav in previous.uavs]
            replanned = [i for i in replanned if i in planned_ids
                         and timed[planned_ids.index(i)].arrival_time > start_time + MIN_REPLAN_LEAD]
            if not replanned:
                self.get_logger().info(f"replan ({reason}) skipped: every UAV concerned is (almost) at its goal")
                return
            rows = [planned_ids.index(i) for i in replanned]
            starts = np.array([timed[row].position_at(start_time) for row in rows])
            current_paths = [np.vstack([starts[k], timed[row].waypoints[timed[row].times > start_time]])
                             for k, row in enumerate(rows)]
            others = [timed[row] for row in range(len(timed)) if row not in rows]
            goals = self.scenario.goals[[self.ids.index(i) for i in replanned]]
            scenario = replace(self.planning_scenario, uav_ids=np.array(replanned), starts=starts, goals=goals)
            self.plan_id += 1
        replanning = previous is not None or reason == "takeover"
        algorithm = self._param("algorithm")
        iterations = int(self._param("replan_iterations" if replanning else "max_iterations"))

        def progress(uav_id: int, info, cost) -> None:  # (every stride-th iteration and the last)
            msg = PlannerProgress(plan_id=self.plan_id, uav_id=uav_id, algorithm=algorithm,
                                  iteration=info.iteration, max_iterations=iterations,
                                  best_fitness=float(info.best_fun), length=float(cost.length),
                                  terrain=float(cost.f_tr), collision=float(cost.f_co),
                                  constraint_penalty=float(cost.constraint_penalty),
                                  fractional_order=float(info.beta))
            msg.header.stamp = self.get_clock().now().to_msg()
            self.published.publish(self.progress_pub, msg)

        began = time.monotonic()
        plan = self.planning.plan(
            progress, int(self._param("progress_stride")), scenario=scenario, method=algorithm,
            seed=int(self._param("seed")) + self.plan_id, n_waypoints=int(self._param("n_waypoints")),
            n_particles=int(self._param("n_particles")), max_iter=iterations, starts=starts, start_time=start_time,
            others=others, attempts=int(self._param("replan_attempts" if replanning else "attempts")),
            dynamic_obstacles=(observed or self.observed_obstacles) if replanning else None,
            initial_paths=current_paths,
            options=None if algorithm not in METHODS else parse_options(algorithm, self._param(f"{algorithm}_options")))
        wall = time.monotonic() - began
        if previous is None:
            self.last_plan_wall = wall
        else:
            fresh = dict(zip(replanned, plan.uavs, strict=True))
            plan = replace(previous, uavs=tuple(fresh.get(uav.uav_id, uav) for uav in previous.uavs),
                           start_time=start_time, wall_time=wall, method=algorithm)
        self.threat_time = math.inf
        stamp = time_msg(start_time) if self.lockstep else self.get_clock().now().to_msg()
        msg = plan_to_msg(plan, self.plan_id, stamp)
        self.current_plan, self.current_msg = plan, msg
        for uav_id, path in zip(msg.uav_ids, msg.paths, strict=True):
            self.published.publish(self.path_pubs[uav_id], path)
        self.published.publish(self.plan_pub, msg)
        with self._sync_lock:
            self.published_plan_id = self.plan_id
            self.pending = None
        feasible = sum(cost.feasible for cost in msg.costs)
        self.get_logger().info(
            f"plan {self.plan_id} ({reason}, {algorithm}, UAVs {replanned}): fitness {msg.total_fitness:.3f}, "
            f"{feasible}/{len(msg.costs)} feasible, {wall:.2f} s wall, departing t={start_time:.1f} s")

    def stop(self) -> None:
        with self._jobs_ready:
            self._stopping = True
            self._jobs_ready.notify()
        self.planning.stop()


def main(args: list[str] | None = None) -> None:
    with topics.node_process() as stopping:
        topics.init(args)
        node = None
        try:
            if not stopping.is_set():
                node = PlannerNode()
                topics.spin([node], stopping, SingleThreadedExecutor())  # planning has its own worker thread
        except (ScenarioError, ValueError) as error:
            if stopping.is_set():
                return
            print(f"planner: {error}", file=sys.stderr)
            raise SystemExit(2) from None
        finally:
            topics.bound_teardown()
            if node is not None:
                node.stop()
                print(node.published.line(), flush=True)
                node.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    main()
