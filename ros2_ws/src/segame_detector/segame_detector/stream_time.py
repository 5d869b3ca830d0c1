"""The detector's windows in stream time: seconds of the frames' own capture stamps, not counts of frames.

A loaded machine judges fewer of a stream's frames (the reader hands out the newest, video_source.py) and a
loaded sim draws fewer; what the detector concludes must not depend on how many it judged. Its settings that
count frames (the background's warm-up and learning rates, the tracker's hits before a proposal inside a
change extends a track, the classifier's successive frames) are given at `REFERENCE_INTERVAL`, the 15 fps of
the clips they were chosen on (docs/detector-tuning.md), and converted here to the same stream time at the
interval the stream is judged at: a count to the frames of that time, a per-frame learning rate to the rate
that forgets as much of the past in that time.
"""

from __future__ import annotations

import statistics
from collections import deque

REFERENCE_INTERVAL = 1.0 / 15.0  # [s] the frame interval the per-frame settings were chosen at


def learning_rate(alpha: float, gap: float) -> float:
    """The per-frame learning rate `alpha` (at REFERENCE_INTERVAL) of a frame `gap` [s] after the last one: the
    model keeps (1 - alpha) of the past per reference interval, so (1 - alpha)^(gap / REFERENCE_INTERVAL) of it
    over the gap."""
    return 1.0 - (1.0 - alpha) ** (max(gap, 0.0) / REFERENCE_INTERVAL)


class StreamClock:
    """The interval at which a stream is judged: the median over the last `keep` intervals between the capture
    stamps of the frames given (frames skipped by a slow reader lengthen it)."""

    def __init__(self, keep: int = 15) -> None:
        self._intervals: deque[float] = deque(maxlen=keep)
        self._last: float | None = None

    def tick(self, t: float) -> float | None:
        """A frame captured at t [s]; the stream time since the frame before (None: the first, or not later)."""
        gap = t - self._last if self._last is not None and t > self._last else None
        if gap is not None:
            self._intervals.append(gap)
        self._last = t if self._last is None else max(t, self._last)
        return gap

    @property
    def interval(self) -> float | None:
        """[s] the median interval of the frames judged lately, None before two frames."""
        return statistics.median(self._intervals) if self._intervals else None

    def frames(self, count: int, least: int = 1) -> int:
        """The frames, at the interval the stream is judged at, of the stream time `count` frames take at
        REFERENCE_INTERVAL (at least `least`; `count` itself while the interval is unknown)."""
        interval = self.interval
        if not interval:
            return max(count, least)
        return max(least, round(count * REFERENCE_INTERVAL / interval))
