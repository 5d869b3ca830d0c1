"""Each simulated camera in a process of its own: its whole fake RLC-823A (HTTP API, ONVIF, RTSP, HTTP-FLV, Snap;
plan_cameras.SimCamera), so that its renders and encodes hold no other camera's interpreter lock, nor the sim
node's (three cameras sharing the node's process served 2.0-2.5 of 10 fps to each client beside two busy loops,
each in its own 3.6-4.8: docs/sim.md, "Processes").

A spawner is forked before the sim starts ROS (start_camera_spawner: a fork after rclpy.init would copy DDS
threads' locks, and a fresh interpreter takes seconds to import the renderer on a loaded machine); it forks one
camera process per camera the node asks for and hands it its end of a pipe to the node. Over that pipe the
camera process is told what the node's drone is told (world/drone_copy.py: each path with its instant, each new
flight, each vehicle sample), so it flies its own copy of the one trajectory, and sends back the truth of every
frame it draws (at the instant it drew it, the instant its stream carries) and, when asked, the frames.

A camera process ends when the node tells it to stop, when its pipe closes (the node ended, however it ended),
or on SIGTERM; it ignores SIGINT (a Ctrl-C reaches every process of the terminal's group, and the node's own
stop then ends its cameras after their clients). The spawner ends when its pipe closes.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import signal
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing import reduction
from multiprocessing.connection import Connection
from pathlib import Path

from .plan_cameras import CameraSetup, SimCamera, moved_setup
from .world.drone_copy import DroneCopy
from .world.flight import FlightLimits, TimedPath
from .world.site import World

STATUS_PERIOD = 1.0  # [s] between two reports of the camera's stream count to the node
# added niceness of each camera process: its renders and encodes are the sim's work that can give way, the node's
# DDS side and the Odometry truth (both at the sim's own niceness) must not; the trial's per-camera drivers and
# detectors run 5 below the sim (segame_trial.run.CONSUMER_NICE), still below the cameras
CAMERA_NICE = 3


@dataclass(frozen=True)
class CameraOrder:
    """What a camera process starts from: its camera, the world, and the drone as the node has it now."""

    setup: CameraSetup
    world: World
    credentials: tuple[str, str]
    drone: DroneCopy
    truth_log: Path | None
    ports: tuple[int, int, int]  # HTTP API, RTSP, ONVIF; 0 = any free
    publish_images: bool = False


class CameraStartError(Exception):
    """A camera process that could not start its camera (the reason, one line)."""


class CameraProcess:
    """The node's side of one camera process: what it tells it, and what it hears back on a thread of its own."""

    def __init__(self, setup: CameraSetup, conn: Connection, pid: int) -> None:
        self.setup, self.pid = setup, pid
        self._conn, self._send_lock = conn, threading.Lock()
        self.addresses: dict[str, str] = {}
        self.active_streams = 0
        self._stopping = False
        self._listener: threading.Thread | None = None
        self.ended = threading.Event()  # its pipe closed: the process is gone

    def wait_ready(self, timeout: float) -> None:
        """Until the camera serves (its addresses known); CameraStartError if it cannot, killed if it hangs."""
        try:
            if not self._conn.poll(timeout):
                self.kill()
                raise CameraStartError(f"its process (pid {self.pid}) did not start within {timeout:g} s")
            kind, detail = self._conn.recv()
        except (EOFError, OSError) as exc:
            raise CameraStartError(f"its process (pid {self.pid}) ended at start ({type(exc).__name__})") from exc
        if kind != "ready":
            raise CameraStartError(detail)
        self.addresses = detail

    def listen(self, on_truth: Callable[..., None], on_image: Callable[..., None]) -> None:
        """Hear its frames' truth (stream, frame, instant [s], map yaw [rad], FrameTruth | None) and its frames
        (instant [s], bgr image) until its pipe closes."""
        self._listener = threading.Thread(target=self._listen, args=(on_truth, on_image),
                                          name=f"camera_{self.setup.camera_id}", daemon=True)
        self._listener.start()

    def _listen(self, on_truth: Callable[..., None], on_image: Callable[..., None]) -> None:
        handlers = {"truth": on_truth, "image": on_image,
                    "streams": lambda count: setattr(self, "active_streams", count)}
        try:
            while True:
                kind, *detail = self._conn.recv()
                try:
                    handlers[kind](*detail)
                except Exception as exc:  # a publisher gone at shutdown; never this thread
                    if not self._stopping:
                        print(f"sim: camera {self.setup.camera_id}: {kind}: {type(exc).__name__}: {exc}",
                              file=sys.stderr, flush=True)
        except (EOFError, OSError):
            pass
        finally:
            self.ended.set()

    @property
    def url(self) -> str:
        return self.addresses["url"]

    @property
    def onvif_url(self) -> str:
        return self.addresses["onvif_url"]

    def rtsp_url(self, path: str = "/h264Preview_01_main") -> str:
        return self.addresses["rtsp_url"] + path

    def _send(self, *message) -> None:
        with self._send_lock:
            try:
                self._conn.send(message)
            except OSError:  # the process is gone: its listener says so
                pass

    def tell(self, path: TimedPath, at: float) -> None:
        self._send("tell", path, at)

    def add_sample(self, t: float, position, velocity) -> None:
        self._send("sample", t, tuple(position), tuple(velocity))

    def new_flight(self, limits: FlightLimits, seed: int, truth_log: Path | None) -> None:
        self._send("new_flight", limits, seed, truth_log)

    def move(self, mount: tuple[float, float, float], psi0: float, half_sweep: float) -> str:
        """As SimCamera.move: '' when moved, else why not (the camera unchanged)."""
        setup, why = moved_setup(self.setup, mount, psi0, half_sweep)
        if not why:
            self.setup = setup
            self._send("move", mount, psi0, half_sweep)
        return why

    def stop(self) -> None:
        """Tell it to stop (it ends its clients' streams and exits); `join` waits for that."""
        self._stopping = True
        self._send("stop")

    def join(self, timeout: float) -> None:
        """Wait up to `timeout` [s] for the process to end after `stop`, then kill it."""
        if not self.ended.wait(timeout):
            self.kill()
        if self._listener is not None:
            self._listener.join(timeout=1.0)
        self._conn.close()

    def kill(self) -> None:
        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


class CameraSpawner:
    """The node's side of the spawner: start_camera_spawner()'s, forked before ROS."""

    def __init__(self, conn: Connection, process: multiprocessing.Process) -> None:
        self.connection, self.process = conn, process
        self._lock = threading.Lock()

    def start(self, order: CameraOrder) -> CameraProcess:
        """A camera process forked for `order` (not yet serving: CameraProcess.wait_ready)."""
        ours, theirs = multiprocessing.Pipe()
        try:
            with self._lock:
                self.connection.send(order)
                reduction.send_handle(self.connection, theirs.fileno(), self.process.pid)
                pid = self.connection.recv()
        except (EOFError, OSError) as exc:
            ours.close()
            raise CameraStartError(f"the camera spawner is gone ({type(exc).__name__})") from exc
        finally:
            theirs.close()
        if isinstance(pid, str):
            ours.close()
            raise CameraStartError(pid)
        return CameraProcess(order.setup, ours, pid)

    def close(self) -> None:
        self.connection.close()  # the spawner ends when its pipe does
        self.process.join(timeout=2.0)
        if self.process.is_alive():
            self.process.kill()


def start_camera_spawner() -> CameraSpawner:
    """The spawner, forked now (before rclpy.init, no thread running)."""
    fork = multiprocessing.get_context("fork")
    ours, theirs = fork.Pipe()
    process = fork.Process(target=_serve_spawns, args=(theirs, ours), name="sim_cameras", daemon=True)
    process.start()
    theirs.close()
    return CameraSpawner(ours, process)


def _serve_spawns(conn: Connection, sims_end: Connection) -> None:
    """The spawner's body: one camera process forked per order, until the node closes the pipe."""
    sims_end.close()  # the node's end, inherited by the fork: closed here, so the node's close ends this
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the node's stop closes the pipe
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # camera processes reaped as they end
    import av  # noqa: F401 - the encoder, imported once here rather than by every camera's first client

    while True:
        try:
            order = conn.recv()
            fd = reduction.recv_handle(conn)
        except (EOFError, OSError):
            return
        try:
            pid = os.fork()
        except OSError as exc:
            os.close(fd)
            conn.send(f"cannot fork its process: {exc.strerror}")
            continue
        if pid == 0:
            conn.close()
            signal.signal(signal.SIGCHLD, signal.SIG_DFL)
            os.nice(CAMERA_NICE)
            code = 1
            try:
                code = serve_camera(Connection(fd), order)
            except BaseException as exc:  # one line, never a traceback; the node reports the process ended
                print(f"sim: camera {order.setup.camera_id}: {type(exc).__name__}: {exc}", file=sys.stderr,
                      flush=True)
            finally:
                os._exit(code)
        os.close(fd)
        conn.send(pid)


class _Outbox:
    """Messages to the node, in order, sent by a thread of their own: a node slow to read them holds up none of
    the camera's encoders (a frame for the image topic is sent by its own thread, which it does hold up)."""

    def __init__(self, conn: Connection) -> None:
        self._conn, self._lock, self._queue = conn, threading.Lock(), queue.SimpleQueue()
        self._thread = threading.Thread(target=self._drain, name="outbox", daemon=True)
        self._thread.start()

    def put(self, *message) -> None:
        self._queue.put(message)

    def send_now(self, *message) -> bool:
        with self._lock:
            try:
                self._conn.send(message)
                return True
            except OSError:
                return False

    def _drain(self) -> None:
        while (message := self._queue.get()) is not None:
            if not self.send_now(*message):
                return

    def close(self, timeout: float) -> None:
        """Send what is queued (for at most `timeout` [s]), then no more."""
        self._queue.put(None)
        self._thread.join(timeout)


def serve_camera(conn: Connection, order: CameraOrder) -> int:
    """A camera process' body: serve the camera until told to stop, the pipe closes or SIGTERM; the exit code."""
    stop = threading.Event()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    outbox = _Outbox(conn)
    setup = order.setup
    try:
        camera = SimCamera(setup, order.world, order.credentials, order.drone.drone_at, order.truth_log,
                           lambda *truth: outbox.put("truth", *truth), *order.ports)
    except OSError as exc:
        outbox.put("failed", exc.strerror or str(exc))
        outbox.close(timeout=5.0)
        return 1
    outbox.put("ready", {"url": camera.url, "onvif_url": camera.onvif_url,
                         "rtsp_url": camera.rtsp.url("")})
    threading.Thread(target=_obey, args=(conn, camera, order.drone, stop), name="orders", daemon=True).start()
    if order.publish_images:
        threading.Thread(target=_send_images, args=(camera, outbox, stop), name="images", daemon=True).start()
    try:
        while not stop.wait(STATUS_PERIOD):
            outbox.put("streams", camera.active_streams)
    finally:
        camera.stop()
        outbox.close(timeout=1.0)
    return 0


def _obey(conn: Connection, camera: SimCamera, drone: DroneCopy, stop: threading.Event) -> None:
    """The node's orders, until it says stop or its pipe closes."""
    try:
        while not stop.is_set():
            kind, *detail = conn.recv()
            if kind == "stop":
                break
            if kind == "tell":
                drone.tell(*detail)
            elif kind == "sample":
                drone.add_sample(*detail)
            elif kind == "new_flight":
                limits, seed, truth_log = detail
                drone.new_flight(limits)
                _new_flight(camera, seed, truth_log)
            elif kind == "move":
                camera.move(*detail)
    except (EOFError, OSError):
        pass
    finally:
        stop.set()


def _new_flight(camera: SimCamera, seed: int, truth_log: Path | None) -> None:
    try:
        camera.new_flight(seed, truth_log)
    except OSError as exc:
        print(f"sim: camera {camera.setup.camera_id}: truth log {truth_log}: {exc.strerror}; no truth log",
              file=sys.stderr, flush=True)
        camera.new_flight(seed, None)


def _send_images(camera: SimCamera, outbox: _Outbox, stop: threading.Event) -> None:
    """The camera's frames as they are drawn, one more client of it: a tick the node is too slow for is skipped."""
    video = camera.state.video
    for _, image, t in video.paced_frames(camera.state.stopping, stop.is_set, limit=float("inf")):
        if not outbox.send_now("image", t, image):
            return
