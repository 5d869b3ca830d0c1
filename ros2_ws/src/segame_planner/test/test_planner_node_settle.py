"""The planner node answers a solve request once: a newer request's supersede (on the executor) and the solve's end
(on its thread) settle the same future, and the one that comes second leaves it as it is, without an exception
in a future's callback (which concurrent.futures prints as a traceback in the node's output)."""

import os
import threading
import time
from concurrent.futures import Future

import pytest
import rclpy
from segame_planner.planner_node import PlannerNode


@pytest.fixture(scope="module")
def planner():
    context = rclpy.Context()  # its own: another test of this process may hold the default one
    rclpy.init(context=context, domain_id=200 + os.getpid() % 30)  # apart from the system tests' domains 1-100
    node = PlannerNode(context=context)
    try:
        deadline = time.monotonic() + 120.0
        while not node._pending.done() and time.monotonic() < deadline:  # its start-up solve of the case study
            time.sleep(0.05)
        assert node._pending.done(), "the start-up solve did not end in 120 s"
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def _recording(errors: list, call, *args):
    def run() -> None:
        try:
            call(*args)
        except Exception as exc:  # noqa: BLE001 - the test's verdict
            errors.append(exc)
    return threading.Thread(target=run)


def test_a_supersede_while_a_solve_is_answered_leaves_the_answer(planner, monkeypatch):
    outer, inner = Future(), Future()
    inner.set_result(None)
    planner._pending, planner._cancel_current = outer, lambda: None
    entered, release = threading.Event(), threading.Event()
    answer = (True, "plan p: converged", None)

    def slow_outcome(_inner):  # the plan being published when the newer request arrives
        entered.set()
        release.wait(10.0)
        return answer

    monkeypatch.setattr(planner, "_outcome", slow_outcome)
    errors: list = []
    finisher = _recording(errors, planner._finish, inner, outer)
    finisher.start()
    assert entered.wait(10.0)
    superseder = _recording(errors, planner._supersede)
    superseder.start()
    time.sleep(0.3)  # the supersede reaches the request while its plan is published
    release.set()
    finisher.join(10.0)
    superseder.join(10.0)
    assert errors == [] and outer.result() == answer, (errors, outer.result())


def test_a_solve_ending_after_its_supersede_drops_its_outcome(planner, monkeypatch):
    outer, inner = Future(), Future()
    inner.set_result(None)
    planner._pending, planner._cancel_current = outer, lambda: None
    published = []
    monkeypatch.setattr(planner, "_outcome", lambda _inner: published.append(1) or (True, "plan q", None))
    planner._supersede()
    planner._finish(inner, outer)
    assert not outer.result()[0] and "superseded" in outer.result()[1] and published == []
