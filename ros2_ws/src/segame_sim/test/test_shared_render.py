"""One render per camera tick, shared by every client of the camera: three clients streaming at once cost
the renders of one, and at each tick they are all sent the same frame with the same instant."""

import math
import threading
import time

import numpy as np
from segame_sim.fakes.pan_model import PanModel, PanModelConfig
from segame_sim.fakes.video import CameraVideo, VideoConfig
from segame_sim.world.objects import Prism
from segame_sim.world.site import World

WORLD = World((Prism(np.array([[10.0, -5.0], [14.0, -5.0], [14.0, 5.0], [10.0, 5.0]]), 8.0),), (-50, 50, -50, 50),
              {}, "0" * 64)


def test_three_clients_share_one_render_per_tick():
    model = PanModel(PanModelConfig(counts_per_degree=20.0, start_pan=0.0), clock=time.time)
    video = CameraVideo(VideoConfig(mount=(0.0, 0.0, 4.0), home_heading=0.0, width=160, height=90, fps=20.0), WORLD,
                        model)
    stop = threading.Event()
    sent: dict[int, list] = {0: [], 1: [], 2: []}

    def client(k: int) -> None:
        for _, image, t in video.paced_frames(stop, lambda: False):
            sent[k].append((t, image))

    threads = [threading.Thread(target=client, args=(k,)) for k in sent]
    for thread in threads:
        thread.start()
    time.sleep(2.0)
    stop.set()
    for thread in threads:
        thread.join(5.0)
    frames = sum(len(v) for v in sent.values())
    assert frames >= 3 * 10, frames
    assert video.renders <= max(len(v) for v in sent.values()) + 2, (video.renders, frames)  # not one per client
    instants = [{t for t, _ in v} for v in sent.values()]
    shared = instants[0] & instants[1] & instants[2]
    assert len(shared) >= 0.8 * min(len(s) for s in instants)
    by_instant = {t: image for t, image in sent[0]}
    for t, image in sent[1]:
        if t in by_instant:
            assert image is by_instant[t] or np.array_equal(image, by_instant[t])
    assert not math.isnan(sum(shared))
