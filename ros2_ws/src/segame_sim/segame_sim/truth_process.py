"""The sim's Odometry truth (/segame/sim/truth) in a process of its own, so that it keeps its rate beside the
cameras' rendering and encoding (in one process they share one interpreter lock: a renderer preempted while
holding it stalls the truth as long as the machine keeps it off a core).

The process flies its own copy of the drone (world/drone_copy.py; a Flight is a pure function of the paths and
the instants they take effect), told each new path with the instant the sim node gave its own, or the
same vehicle telemetry (`drone_source: redteam_truth`), so its truth is the drone the cameras draw. It is
forked before the sim starts ROS (a fork after rclpy.init would copy DDS threads' locks, and a fresh interpreter
took seconds to import rclpy on a loaded machine), waits for its TruthSettings on the pipe, and ends when the
sim closes the pipe (or dies), on SIGINT or SIGTERM.
"""

from __future__ import annotations

import multiprocessing
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection

from .world.drone_copy import DroneCopy
from .world.flight import Flight, FlightLimits, TimedPath

# [s] of missed ticks the truth publishes at once on waking late; more (a process stopped, not preempted) is dropped
MAX_BACKLOG = 0.2


@dataclass(frozen=True)
class TruthSettings:
    rate: float  # [Hz]
    frame_id: str
    child_frame_id: str
    limits: FlightLimits
    path: TimedPath | None  # the first path, if the sim has one at start
    vehicle_topic: str = ""  # nav_msgs/Odometry of a vehicle to follow instead of flying paths


def follow_vehicle(node, topic: str, qos, on_sample: Callable[[float, tuple, tuple], None]) -> None:
    """`on_sample(t [s], position [m], velocity [m/s])` for each nav_msgs/Odometry on `topic` (the red team's
    /segame/redteam/truth), map frame; DroneCopy.add_sample takes them."""
    from nav_msgs.msg import Odometry
    from segame_common.time_conversions import seconds_from_time

    def on_odometry(msg: Odometry) -> None:
        p, v = msg.pose.pose.position, msg.twist.twist.linear
        on_sample(seconds_from_time(msg.header.stamp), (p.x, p.y, p.z), (v.x, v.y, v.z))

    node.create_subscription(Odometry, topic, on_odometry, qos)


def next_deadline(deadline: float, period: float, now: float, max_backlog: float = MAX_BACKLOG) -> float:
    """The tick after `deadline` [s] on the fixed schedule (absolute deadlines, no drift): a tick the process woke
    late for is published at once, stamped when it is published (the instant it describes), and the next comes on
    schedule, so the mean rate holds. A backlog longer than `max_backlog` [s] (the process was stopped) starts the
    schedule again from `now` rather than bursting it out."""
    following = deadline + period
    return following if now - following <= max_backlog else now


def start_truth_process(inherited: tuple[Connection, ...] = ()):
    """The truth process, forked now (before rclpy.init, no thread running), and the sim's end of its pipe:
    send it TruthSettings first, then (path, instant) pairs and the FlightLimits of each new flight. `inherited`:
    the sim's ends of other pipes, closed in the fork so that only the sim holds them."""
    fork = multiprocessing.get_context("fork")
    ours, theirs = fork.Pipe()
    process = fork.Process(target=serve_truth, args=(theirs, (ours, *inherited)), name="sim_truth", daemon=True)
    process.start()
    theirs.close()
    return ours, process


def serve_truth(conn, sims_ends: tuple[Connection, ...] = ()) -> None:
    """The process' body: publish the drone's state at the settings' rate until told to stop."""
    for end in sims_ends:
        end.close()  # the sim's ends, inherited by the fork: closed here, so the sim's close ends this
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from segame_common.qos import STATE_QOS
    from segame_common.time_conversions import time_from_seconds
    from std_msgs.msg import Header

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        settings = conn.recv()
    except (EOFError, OSError):  # the sim stopped before it started its node
        return
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("sim_truth")
    drone = DroneCopy(settings.limits, None if settings.path is None else Flight(settings.path, settings.limits))
    if settings.vehicle_topic:
        follow_vehicle(node, settings.vehicle_topic, STATE_QOS, drone.add_sample)
    publisher = node.create_publisher(Odometry, "/segame/sim/truth", STATE_QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=_read_paths, args=(conn, drone, stop), daemon=True).start()
    spinner = threading.Thread(target=_spin, args=(executor, stop), daemon=True)
    spinner.start()

    def publish() -> None:
        if drone.flight is None:
            return
        t = node.get_clock().now().nanoseconds * 1e-9
        p, v = drone.flight.state(t)
        msg = Odometry(header=Header(stamp=time_from_seconds(t), frame_id=settings.frame_id),
                       child_frame_id=settings.child_frame_id)
        msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = (float(x) for x in p)
        msg.pose.pose.orientation.w = 1.0
        msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.linear.z = (float(x) for x in v)
        publisher.publish(msg)

    period, deadline = 1.0 / settings.rate, time.monotonic()
    try:
        while not stop.is_set():
            publish()
            deadline = next_deadline(deadline, period, time.monotonic())
            stop.wait(max(0.0, deadline - time.monotonic()))
    finally:
        stop.set()
        spinner.join(timeout=1.0)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def _spin(executor, stop: threading.Event) -> None:
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.1)


def _read_paths(conn, drone: DroneCopy, stop: threading.Event) -> None:
    """(path, instant) pairs, and FlightLimits that start a new flight, from the sim node until it closes the pipe
    or dies."""
    try:
        while not stop.is_set():
            message = conn.recv()
            if isinstance(message, FlightLimits):
                drone.new_flight(message)
            else:
                drone.tell(*message)
    except (EOFError, OSError):
        stop.set()
