"""When a process's batched agent answers go out (uav_agent.batch_completion.BatchCompletion): pure."""

from __future__ import annotations

from uav_agent.batch_completion import Batch, BatchCompletion

S = 1_000_000_000  # ns per s


def completion(*members: int) -> BatchCompletion[str, str]:
    batch: BatchCompletion[str, str] = BatchCompletion()
    for uav_id in members:
        batch.join(uav_id)
    return batch


def test_a_batch_goes_out_once_every_member_has_answered_its_stamp() -> None:
    b = completion(0, 1, 2)
    assert b.answer(0, 1 * S, "t1", (0.0, 0.0, 1.0), "status 0", wall=0.0) == []
    assert b.answer(2, 1 * S, "t1", None, "status 2", wall=0.1) == []  # arrived: an answer without a command
    assert b.answer(1, 1 * S, "t1", (0.0, 0.0, 2.0), None, wall=0.2) == [
        Batch("t1", {0: (0.0, 0.0, 1.0), 1: (0.0, 0.0, 2.0)}, ["status 0", "status 2"])]
    assert b.flush() is None  # nothing pending


def test_an_answer_for_another_stamp_first_sends_the_incomplete_batch() -> None:
    b = completion(0, 1)
    b.answer(0, 2 * S, "t2", (1.0, 0.0, 0.0), None, wall=0.0)
    sent = b.answer(1, 3 * S, "t3", (2.0, 0.0, 0.0), None, wall=0.5)
    assert sent == [Batch("t2", {0: (1.0, 0.0, 0.0)}, [])]  # member 1 answered a later stamp
    assert b.stamp == "t3" and b.since == 0.5
    assert b.answer(0, 3 * S, "t3", (3.0, 0.0, 0.0), None, wall=0.6) == [
        Batch("t3", {1: (2.0, 0.0, 0.0), 0: (3.0, 0.0, 0.0)}, [])]
    assert b.answer(1, 3 * S, "t3", (2.0, 0.0, 0.0), None, wall=0.7) == [  # the world asks again: sent again
        Batch("t3", {1: (2.0, 0.0, 0.0)}, [])]


def test_a_member_ahead_completes_the_older_stamp_of_the_others() -> None:
    b = completion(0, 1)
    b.answer(1, 5 * S, "t5", (1.0, 1.0, 1.0), None, wall=0.0)
    b.answer(1, 5 * S, "t5", None, None, wall=0.0)  # (no command the second time: the first stays)
    b.flush()
    assert b.answer(0, 4 * S, "t4", (0.5, 0.0, 0.0), None, wall=0.1) == [Batch("t4", {0: (0.5, 0.0, 0.0)}, [])]


def test_a_stale_batch_goes_out_as_it_is() -> None:
    b = completion(0, 1)
    assert b.stale(timeout=0.0, wall=100.0) is None  # nothing pending
    b.answer(0, 1 * S, "t1", None, "status 0", wall=10.0)  # a status alone is sent too
    assert b.stale(timeout=1.0, wall=11.0) is None  # exactly the timeout
    assert b.stale(timeout=1.0, wall=11.5) == Batch("t1", {}, ["status 0"])
    assert b.stale(timeout=1.0, wall=20.0) is None  # sent once
