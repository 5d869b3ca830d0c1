"""The video source's reading and reconnecting, against an encoded stream and a camera that answers but stalls."""

from __future__ import annotations

import time
from fractions import Fraction

import av
import numpy as np
from segame_detector.video_source import VideoSource


def write_flv(path, frames: int, gop: int, width: int = 64, height: int = 48) -> None:
    """An H.264 FLV of `frames` frames at 10 fps with a keyframe every `gop` frames (libx264, as the sim)."""
    with av.open(str(path), mode="w", format="flv") as container:
        stream = container.add_stream("libx264", rate=10, options={"preset": "ultrafast", "tune": "zerolatency",
                                                                   "g": str(gop), "keyint_min": str(gop)})
        stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
        stream.codec_context.time_base = Fraction(1, 1000)
        for k in range(frames):
            image = np.full((height, width, 3), 40 + 15 * k, np.uint8)
            frame = av.VideoFrame.from_ndarray(image, format="bgr24")
            frame.pts, frame.time_base = 100 * k, Fraction(1, 1000)
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)


def test_the_frames_read_while_the_stream_is_probed_are_decoded(tmp_path):
    """A stream whose only keyframe is its first: every frame is decoded. FFmpeg's `nobuffer` drops what the
    probe read, that keyframe with it, and nothing after it decodes until the next one (at a slow camera's
    rate a GOP is longer than the read deadline: such a stream was never read)."""
    path = tmp_path / "one_gop.flv"
    write_flv(path, frames=12, gop=250)
    source = VideoSource(str(path), time.time, backoff_base=60.0)
    source.start()
    deadline = time.monotonic() + 10.0
    while source.reconnects == 0 and time.monotonic() < deadline:  # the file's end is the stream's
        time.sleep(0.01)
    source.stop()
    assert source.decoded == 12, (source.decoded, source.state, source.detail)


class _Answered:
    def close(self) -> None:
        pass


def _attempts(source: VideoSource, opened: bool, attempts: int) -> list[float]:
    """The reconnect delays of `attempts` tries at a camera that answers (`opened`: the stream opens and then
    yields no frame before the read deadline) or cannot be opened."""
    delays: list[float] = []
    source._open = lambda: _Answered() if opened else None
    source._read = lambda container: 0

    def wait(delay: float) -> bool:
        delays.append(delay)
        if len(delays) >= attempts:
            source._stop.set()
        return source._stop.is_set()

    source._stop.wait = wait
    source._run()
    return delays


def test_a_camera_that_answers_but_stalls_is_retried_at_the_base_delay():
    """A slow but live camera (its stream opens, no frame comes within the read deadline) is opened again after
    the backoff's base each time; only a camera that cannot be opened backs off towards the cap."""
    slow = _attempts(VideoSource("http://127.0.0.1:9/flv", time.time, backoff_base=1.0, backoff_max=30.0),
                     opened=True, attempts=6)
    assert len(slow) == 6 and max(slow) <= 1.0, slow
    away = _attempts(VideoSource("http://127.0.0.1:9/flv", time.time, backoff_base=1.0, backoff_max=30.0),
                     opened=False, attempts=6)
    assert away[-1] >= 0.8 * 30.0, away  # 1, 2, 4, 8, 16, 30 (jittered down by at most 20 %)
