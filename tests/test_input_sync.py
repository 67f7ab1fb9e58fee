"""When an agent answers its own states (uav_agent.input_sync.InputSync): pure, wall time and stamps passed in."""

from __future__ import annotations

import pytest

from uav_agent.input_sync import InputSync, OwnState

S = 1_000_000_000  # ns per s


def sync(plans: set[int] | None = None, **settings: float | bool) -> InputSync[str, str]:
    known = {0} if plans is None else plans
    return InputSync((1, 2), plan_known=lambda plan_id: plan_id in known, **settings)


def test_an_own_state_waits_for_the_neighbours_states_of_its_stamp() -> None:
    s = sync()
    assert s.own_state("t1", 1 * S, 0, wall=10.0) is OwnState.WAITING
    assert s.due(wall=10.0) is None  # no neighbour state yet
    s.neighbour_state(1, 1 * S)
    s.neighbour_state(2, 1 * S - 1)  # stamped before t: not enough
    assert s.due(wall=10.1) is None
    s.neighbour_state(2, 2 * S)  # a later stamp counts
    assert s.due(wall=10.2) == ("t1", True)
    assert s.due(wall=10.3) is None  # answered once
    assert s.sync_timeouts == 0


def test_states_of_other_uavs_do_not_count_and_stamps_only_grow() -> None:
    s = sync()
    s.neighbour_state(7, 5 * S)
    assert 7 not in s.neighbour_ns
    s.neighbour_state(1, 5 * S)
    s.neighbour_state(1, 3 * S)  # an older one arriving late
    assert s.neighbour_ns[1] == 5 * S


def test_after_the_sync_timeout_the_state_is_answered_with_what_has_arrived() -> None:
    s = sync(sync_timeout=1.0)
    s.own_state("t1", 1 * S, 0, wall=10.0)
    s.neighbour_state(1, 1 * S)
    assert s.due(wall=11.0) is None  # exactly the timeout: still waiting
    assert s.due(wall=11.01) == ("t1", False)
    assert s.sync_timeouts == 1


def test_the_plan_named_by_the_state_must_be_there() -> None:
    plans: set[int] = {0}
    s = sync(plans, wait_for_neighbours=False)
    s.own_state("t1", 1 * S, 3, wall=0.0)
    assert not s.inputs_complete(1 * S, 3) and s.due(wall=0.5) is None
    plans.add(3)  # the plan arrives
    assert s.due(wall=0.6) == ("t1", True)
    assert s.inputs_complete(2 * S, -1)  # no plan yet: nothing to wait for


def test_without_waiting_for_neighbours_the_own_state_suffices() -> None:
    s = sync()
    s.configure(wait_for_neighbours=False, sync_timeout=1.0, state_timeout=2.0, status_period=0.5)
    s.own_state("t1", 1 * S, 0, wall=0.0)
    assert s.due(wall=0.0) == ("t1", True)


def test_a_later_arrival_replaces_the_waiting_state_and_the_newest_is_the_agents_time() -> None:
    s = sync()
    s.own_state("t2", 2 * S, 0, wall=0.0)
    s.own_state("t1", 1 * S, 0, wall=0.1)  # arrived later, stamped earlier: it is the one answered
    assert s.newest_own == "t2"
    for n in (1, 2):
        s.neighbour_state(n, 1 * S)
    assert s.due(wall=0.2) == ("t1", True)


def test_the_commanded_stamp_is_repeated_and_older_states_are_ignored() -> None:
    s = sync(wait_for_neighbours=False)
    assert s.own_state("t0", 0, 0, wall=0.0) is OwnState.WAITING  # stamp 0 (t = 0) is a stamp like any
    assert s.due(wall=0.0) == ("t0", True)
    s.commanded(0, "command 0")
    assert s.own_state("t0 again", 0, 0, wall=0.1) is OwnState.REPEAT and s.last_command == "command 0"
    assert s.due(wall=0.1) is None  # the heartbeat waits for nothing
    s.own_state("t2", 2 * S, 0, wall=0.2)
    s.due(wall=0.2)
    s.commanded(2 * S, "command 2")
    assert s.own_state("t1", 1 * S, 0, wall=0.3) is OwnState.OLD
    assert s.newest_own == "t2"


def test_an_answer_without_a_command_is_answered_again() -> None:
    s = sync(wait_for_neighbours=False)
    s.own_state("t1", 1 * S, 0, wall=0.0)
    assert s.due(wall=0.0) == ("t1", True)  # arrived: no command sent, so no commanded stamp
    assert s.own_state("t1", 1 * S, 0, wall=0.1) is OwnState.WAITING


def test_holding_until_a_state_is_answered_and_after_the_state_timeout() -> None:
    s = sync(state_timeout=2.0)
    assert s.holding and not s.starts_holding(wall=100.0)  # holds from the start, nothing new to report
    s.own_state("t1", 1 * S, 0, wall=10.0)
    s.answering()
    assert not s.holding
    assert not s.starts_holding(wall=12.0)  # exactly the timeout
    assert s.starts_holding(wall=12.01) and s.holding
    assert not s.starts_holding(wall=13.0)  # reported once
    s.own_state("t2", 2 * S, 0, wall=13.0)
    s.answering()
    assert not s.holding and not s.starts_holding(wall=14.0)


def test_statuses_are_due_every_period_from_the_first_answered_state() -> None:
    s = sync(status_period=0.5)
    assert s.status_due(0.0, answered=False)  # due, but the period does not start (no command yet)
    assert s.status_due(0.1, answered=False)
    assert s.status_due(0.2, answered=True)  # the period starts here
    assert not s.status_due(0.3, answered=True) and not s.status_due(0.6, answered=True)
    assert s.status_due(0.7, answered=True)
    assert not s.status_due(1.1, answered=True) and s.status_due(1.2, answered=True)


@pytest.mark.parametrize("settings", [{"sync_timeout": 0.25}, {"state_timeout": 0.5}])
def test_settings_changed_at_run_time_apply_to_the_next_decision(settings: dict[str, float]) -> None:
    s = sync()
    values = {"wait_for_neighbours": True, "sync_timeout": 1.0, "state_timeout": 2.0, "status_period": 0.5,
              **settings}
    s.configure(**values)
    s.own_state("t1", 1 * S, 0, wall=0.0)
    assert (s.due(wall=0.3) is not None) == ("sync_timeout" in settings)
    s.answering()
    assert s.starts_holding(wall=0.6) == ("state_timeout" in settings)
