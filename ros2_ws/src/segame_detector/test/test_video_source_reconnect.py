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


REPORTED = 1_700_000_000_000_000  # [us] the sender report's NTP time of RTP pts 0


class _RtspStream:
    """What PyAV shows of an RTSP camera's video: the RTCP sender report's wall time (`start_time_realtime`)
    is unknown until the report arrives, after `report_after` frames (or never); with `first_without_pts` the
    first frame has no pts, as FFmpeg's RTSP demuxer gives the first keyframe after PLAY."""

    def __init__(self, frames: int, report_after: int | None, first_without_pts: bool = False) -> None:
        self.format = type("Format", (), {"name": "rtsp"})()
        self.metadata: dict[str, str] = {}
        self.start_time_realtime = REPORTED if report_after == 0 else None  # 0: read with the open's probe
        stream = type("Stream", (), {"time_base": Fraction(1, 90000)})()
        self.streams = type("Streams", (), {"video": [stream]})()
        self._frames, self._report_after, self._first_without_pts = frames, report_after, first_without_pts

    def decode(self, stream):
        for k in range(self._frames):
            if self._report_after is not None and k == self._report_after:
                self.start_time_realtime = REPORTED
            yield _Decoded(pts=None if k == 0 and self._first_without_pts else 9000 * k)


class _Decoded:
    width, height = 8, 6

    def __init__(self, pts: int) -> None:
        self.pts = pts

    def to_ndarray(self, format: str) -> np.ndarray:
        return np.zeros((self.height, self.width, 3), np.uint8)


def _read_through(container: _RtspStream, clock) -> VideoSource:
    """The source after reading the whole stream (nothing takes a frame: all but the newest count as dropped)."""
    source = VideoSource("rtsp://127.0.0.1:9/h264Preview_01_main", clock)
    source._read(container)
    return source


def test_rtsp_frames_decoded_before_the_first_sender_report_are_held_back():
    """Until the first RTCP sender report no frame of an RTSP stream has a capture time; one handed out then
    would be stamped on arrival, the reader's load in its bearing. Those frames are held back and counted."""
    source = _read_through(_RtspStream(frames=10, report_after=3), time.time)
    assert source.unclocked == 3 and source.dropped == 10 - 3 - 1, (source.unclocked, source.dropped)
    assert source._newest.captured == 1_700_000_000.0 + 0.9  # pts 81000 at 90 kHz after the report's origin


def test_an_rtsp_frame_without_a_pts_is_held_back_though_the_report_came():
    """The first keyframe after PLAY comes out of FFmpeg's RTSP demuxer with no pts although the sender report
    preceded it: it has no capture time either, and is held back and counted, not handed out unstamped."""

    source = VideoSource("rtsp://127.0.0.1:9/h264Preview_01_main", time.time)
    source._read(_RtspStream(frames=10, report_after=0, first_without_pts=True))
    assert source.unclocked == 1 and source.dropped == 10 - 1 - 1, (source.unclocked, source.dropped)
    assert source._newest.captured == 1_700_000_000.0 + 0.9


def test_an_rtsp_camera_that_sends_no_sender_report_is_read_after_the_wait():
    """A camera that never sends a report is not a camera never read: after SENDER_REPORT_WAIT its frames
    are handed out unstamped (the detector then uses its frame_latency)."""
    from segame_detector.video_source import SENDER_REPORT_WAIT

    ticks = iter(np.arange(0.0, 100.0, 1.0))  # [s] one second between decoded frames
    source = _read_through(_RtspStream(frames=10, report_after=None), lambda: float(next(ticks)))
    waited = int(np.ceil(SENDER_REPORT_WAIT)) - 1  # frames decoded within the wait (the clock starts at the open)
    assert source.unclocked == waited and source.dropped == 10 - waited - 1, (source.unclocked, source.dropped)
    assert source._newest is not None and source._newest.captured is None
