"""The simulated facility's cameras, without ROS: each camera of a plan as a fake RLC-823A on 127.0.0.1
(the HTTP API and ONVIF, either of which ptz_driver drives, and the video rendered at that camera's own
pan over HTTP-FLV and RTSP: fakes/reolink.py, fakes/onvif.py, fakes/video.py, fakes/rtsp.py), all rendering one
world and one drone.

Each camera's pan axis runs on the wall clock (time.time, the clock ROS stamps with on this machine),
so the frame times, the truth and the drivers' PtzState stamps are on one clock.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import dataclass, replace
from http.server import ThreadingHTTPServer
from pathlib import Path

from .fakes.onvif import OnvifCamera
from .fakes.onvif import make_handler as onvif_handler
from .fakes.pan_model import PanModel, PanModelConfig
from .fakes.reolink import CameraState, make_handler
from .fakes.rtsp import RtspServer
from .fakes.video import CameraVideo, VideoConfig
from .render.frame import FrameTruth
from .world.objects import Drone
from .world.site import World


class QuietHTTPServer(ThreadingHTTPServer):
    """The camera's HTTP server: a client that resets or breaks its connection costs one log line, not a
    traceback (ThreadingHTTPServer prints the whole of it to stderr)."""

    daemon_threads = True

    def handle_error(self, request, client_address) -> None:
        error = sys.exc_info()[1]
        print(f"camera {self.server_address[1]}: client {client_address[0]}:{client_address[1]}: "
              f"{type(error).__name__}: {error}", file=sys.stderr, flush=True)


HOME_MARGIN = math.radians(10.0)  # [rad] between a sweep's end and the camera's pan end stop


@dataclass(frozen=True)
class CameraSetup:
    camera_id: str
    mount: tuple[float, float, float]  # [m], map frame
    psi0: float  # sweep centre [rad], map frame
    half_sweep: float  # [rad]
    width: int = 640  # [px]
    height: int = 360
    fps: float = 15.0
    hfov: float = math.radians(87.0)  # [rad]
    counts_per_degree: float = 20.0
    seed: int = 0
    installed_home: float | None = None  # [rad] the home heading of a camera already installed (moved, not turned)

    @property
    def home_heading(self) -> float:
        """Map heading of camera pan 0 [rad]: the camera is mounted so that its clockwise pan range starts
        HOME_MARGIN counter-clockwise of the sweep, and the whole sweep lies inside its end stops (a camera
        moved to another plan's mount keeps the home it was installed with)."""
        if self.installed_home is not None:
            return self.installed_home
        return self.psi0 + abs(self.half_sweep) + HOME_MARGIN

    @property
    def start_pan_deg(self) -> float:
        """Camera pan [deg, clockwise from home] that looks at the sweep centre."""
        return math.degrees(self.home_heading - self.psi0) % 360.0


def sweep_problem(home: float, psi0: float, half_sweep: float, axis: PanModelConfig | None = None) -> str:
    """'' when the sweep psi0 +- half_sweep [rad, map] lies within the pan axis' end stops (the RLC-823A's unless
    `axis` is given) from `home` [rad, the map heading of pan 0], else why not."""
    axis = axis or PanModelConfig()
    centre = math.degrees(home - psi0) % 360.0  # clockwise pan of the sweep centre [deg]
    half = math.degrees(abs(half_sweep))
    if axis.pan_min <= centre - half and centre + half <= axis.pan_max:
        return ""
    return (f"the sweep {math.degrees(psi0):.1f} +- {half:.1f} deg needs pans {centre - half:.1f}..{centre + half:.1f} "
            f"deg from home {math.degrees(home):.1f} deg, outside {axis.pan_min:g}..{axis.pan_max:g}")


def moved_setup(setup: CameraSetup, mount: tuple[float, float, float], psi0: float,
                half_sweep: float) -> tuple[CameraSetup, str]:
    """`setup` re-installed at `mount` [m] for the sweep psi0 +- half_sweep [rad] with its home heading kept, and ''; or
    `setup` and why not (the sweep crosses the RLC-823A's pan end stops from that home)."""
    why = sweep_problem(setup.home_heading, psi0, half_sweep)
    if why:
        return setup, why
    return replace(setup, mount=tuple(float(x) for x in mount), psi0=psi0, half_sweep=half_sweep,
                   installed_home=setup.home_heading), ""


class SimCamera:
    def __init__(self, setup: CameraSetup, world: World, credentials: tuple[str, str],
                 drone_at: Callable[[float], Drone | None], truth_log: Path | None = None,
                 on_truth: Callable[[int, int, float, float, FrameTruth | None], None] | None = None,
                 port: int = 0, rtsp_port: int = 0, onvif_port: int = 0) -> None:
        self.setup = setup
        model = PanModel(PanModelConfig(counts_per_degree=setup.counts_per_degree, start_pan=setup.start_pan_deg),
                         clock=time.time)
        self.state = CameraState(credentials[0], credentials[1], model, lease=3600.0, max_sessions=5, login_burst=5,
                                 login_window=60.0, login_cooldown=30.0)
        video = VideoConfig(mount=setup.mount, home_heading=setup.home_heading, width=setup.width, height=setup.height,
                            fps=setup.fps, hfov=setup.hfov, seed=setup.seed)
        self.state.video = CameraVideo(video, world, model, drone_at, truth_log, on_truth)
        with ExitStack() as undo:  # a port that cannot be had closes the ones already bound
            self.server = QuietHTTPServer(("127.0.0.1", port), make_handler(self.state))
            undo.callback(self.server.server_close)
            # ONVIF on the same axis, as the camera answers both (ContinuousMove at HTTP level 4)
            self.onvif = QuietHTTPServer(("127.0.0.1", onvif_port),
                                             onvif_handler(OnvifCamera(credentials[0], credentials[1], model)))
            undo.callback(self.onvif.server_close)
            self.rtsp = RtspServer(self.state.video, credentials, rtsp_port)
            undo.pop_all()
        self.onvif.daemon_threads = True
        self.server.daemon_threads = True
        self._thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": 0.1},
                                        name=f"camera_{setup.camera_id}", daemon=True)
        self._thread.start()
        self._onvif_thread = threading.Thread(target=self.onvif.serve_forever, kwargs={"poll_interval": 0.1},
                                              name=f"onvif_{setup.camera_id}", daemon=True)
        self._onvif_thread.start()

    def move(self, mount: tuple[float, float, float], psi0: float, half_sweep: float) -> str:
        """The camera re-installed at another plan's `mount` with its home heading (and so its drivers' pan frame)
        kept; '' when done, else why not (the new sweep would cross the pan's end stops from that home)."""
        setup, why = moved_setup(self.setup, mount, psi0, half_sweep)
        if not why:
            self.setup = setup
            self.state.video.move(self.setup.mount)
        return why

    def new_flight(self, seed: int, truth_log: Path | None) -> None:
        """Clutter and noise of `seed`, truth rows to `truth_log`: the next flight, as a fresh camera would draw it."""
        self.setup = replace(self.setup, seed=seed)
        self.state.video.new_flight(seed, truth_log)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}"

    @property
    def onvif_url(self) -> str:
        return f"http://127.0.0.1:{self.onvif.server_address[1]}"

    @property
    def active_streams(self) -> int:
        return self.state.video.active_streams

    def stop(self) -> None:
        self.state.stopping.set()
        self.rtsp.stop()
        self.onvif.shutdown()
        self.onvif.server_close()
        self.server.shutdown()
        self.server.server_close()
