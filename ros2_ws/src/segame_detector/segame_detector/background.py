"""A background model that pans with the camera, and the small moving targets that stand out of it.

Per pixel: the background grey level, its variance, and how many frames it has seen, kept in the
current frame's coordinates: at every frame the model is warped by the ego-motion homography
(ego_motion.py), so the panning scene stays registered and only what moves in the world differs.
Pixels newly in view start fresh and are not judged until they have seen `warmup` frames. The
threshold per pixel is the larger of a floor and `k` standard deviations of that pixel's own history,
so a swaying crown or an edge that the warp cannot place to the pixel stops producing targets.
Foreground pixels update the model slowly, so a target that hovers is not absorbed at once.
Proposals are the connected foreground blobs between `min_area` and `max_area` pixels that are small
targets in the frame itself: darker (or brighter) than everything around them by `min_local_contrast`
(a black-hat / top-hat with a structuring element just larger than the blob). The edge of a swaying
crown or a wall the warp misplaces differs from the model, but is no small object of its own.
A drone that flies across such a change merges with it into one blob, which is discarded whole (too large, a
crescent, a sliver). Inside a discarded blob the small objects of the frame itself are proposals too, marked
`within_change`: pixels darker (or brighter) than their surroundings by `min_local_contrast` under a
black-hat (top-hat) of `change_element` px. There are many of them (0.7 a frame in bench_detector's passes 111
and 158), so the tracker lets them extend a track but never start one (tracks.py).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, replace

import cv2
import numpy as np

from .ego_motion import ALIGN_SCALE, AlignConfig, Warp, residual_alignment


@dataclass(frozen=True)
class FaintConfig:
    """A spatial matched filter for targets whose residual is near the noise of one pixel: the range residual
    (`_outside_range`) averaged over 2**level px squares (cv2.INTER_AREA) and smoothed by a 3x3 Gaussian, a
    footprint of about 3 x 2**level px, so a target of that size keeps its contrast while the pixel noise falls by
    about that factor. Each level keeps a variance of its own response (warped with the model, learning as the
    pixel variance does), and a response beyond max(`floor`, `k_sigma` of it) is a faint blob; its proposal is
    made of the full-resolution pixels of its box that differ from the model by `pixel_floor` on its side."""

    # [-] the image shrunk 2**level times, e.g. (1, 2); () turns the channel off, as it is by default: on the sim's
    # PASS clip it added a false track to the hand-set cues, and on segame_scenegen's train clips it found no more
    # of the drone (docs/detector-tuning.md)
    levels: tuple[int, ...] = ()
    k_sigma: float = 4.0  # [-] threshold in the response's own standard deviations
    floor: float = 4.0  # [grey levels] smallest response that counts
    initial_sigma: float = 3.0  # [grey levels] of a response just come into view
    pixel_floor: float = 4.0  # [grey levels] full-resolution pixels of a faint blob's box that belong to it
    local_contrast: float = 6.0  # [grey levels] a faint proposal's local contrast in the frame (min_local_contrast)
    max_blobs: int = 200  # faint blobs per level and frame made into proposals at most (largest response first)
    # [-] local-contrast tests of the frame's budget (BackgroundConfig.max_examined) that go to the strongest faint
    # blobs before the frame's own blobs outside the gates: a scene of swaying crowns fills the budget with its own
    # blobs, of high contrast, and the faint drone would never be examined
    reserve: int = 30


@dataclass(frozen=True)
class BackgroundConfig:
    # [-] the model is kept, warped, compared and learnt at 1/scale of the frame's resolution (cv2.INTER_AREA): those
    # steps touch every pixel, and at 2 they cost a quarter. Each blob found there is refined at full resolution
    # around itself only (_FullRes: its pixels, centroid, contrast mass and local-contrast test from the full frame
    # against the model interpolated there), so a proposal's geometry is the frame's. Sizes and budgets below are
    # full-resolution pixels whatever the scale. 1 by default: at 2 the 2x2 mean halves a 4-10 px drone's contrast,
    # and segame_scenegen's training drones were proposed in 115 of their 300 frames >= 4 px against 151 at 1, while
    # the frame's cost on those clips is mostly its local-contrast tests, which the scale does not change
    # (docs/benchmarks.md, issue 40)
    scale: int = 1
    alpha: float = 0.08  # [-] background learning rate per frame
    alpha_foreground: float = 0.004  # [-] learning rate where the frame is foreground
    alpha_variance: float = 0.02  # [-] the variance remembers longer than the mean: a whole sway of a crown
    k_sigma: float = 4.0  # [-] threshold in the pixel's own standard deviations
    floor: float = 12.0  # [grey levels] smallest difference that counts (4 sigma of a quiet pixel's noise)
    initial_sigma: float = 6.0  # [grey levels] of a pixel that has just come into view
    warmup: int = 4  # [frames] a pixel must have seen before it is judged
    min_area: int = 2  # [px]
    max_area: int = 100_000  # [px] (the detector lowers it to the target image at its nearest range)
    min_local_contrast: float = 12.0  # [grey levels] of a blob against its own surroundings in the frame
    min_fill: float = 0.25  # [-] blob area / box area of a blob above `compact_area`: crescents and slivers
    compact_area: int = 50  # [px] (an edge that moved) are not small targets
    max_elongation: float = 5.0  # [-] box sides longer than this many times the other (plus 2 px) are
    # slivers along an edge whose blur changed (the pan slowing at a reversal), not a small target
    change_element: int = 21  # [px] side of the element that finds small objects inside a discarded blob
    # [px] discarded blobs are searched, smallest box first, up to this many pixels per frame in all, each box counted
    # with the margin of `change_element` on each side that its search reads: a change over most of the frame (the
    # exposure, a jump of the view) is not searched, and the frame's time stays bounded
    change_search_budget: int = 400_000
    # [-] discarded blobs searched per frame at most: each search is a fixed cost (two hats and two labellings of its
    # box) however small the box, and a frame full of edges has thousands of small changes
    max_changes: int = 40
    # [-] blobs whose local contrast is measured per frame, in all (the frame's own blobs first, in falling mean
    # contrast, then the small objects found inside discarded changes): each test is a pair of morphology filters
    # around the blob, the stage's unit of work. A frame that floods (a pan log of the wrong sign, a lens whose
    # distortion the warp misses, a vibrating mount on sharp texture) has thousands of blobs; those past the budget
    # are counted in `Work.blobs_dropped`, never examined
    max_examined: int = 120
    # [px] the tests' pixels per frame, in all: a test reads the frame around its blob (twice the element on each
    # side, the element just larger than the blob), so a large blob's test reads tens of times a small one's: on
    # segame_scenegen train encounter 2 a frame's tests read 0.45 Mpx (mean of 244 frames), and 120 tests of blobs at
    # the target's largest image (70 px at 1280x720) would read 15 Mpx; a cap of 1 Mpx lost the drone in 2 of that
    # clip's 101 frames. The test that would go past it, and every one after it, is dropped and counted
    max_test_pixels: int = 2_000_000
    # the residual alignment of the warp (ego_motion.residual_alignment): the pan reading's error taken out
    align: AlignConfig = AlignConfig()
    # [px] a pixel is compared with the range of the model over the square of this radius around it, not with the
    # model's own pixel: an edge or texture that the warp, a vibrating mount or a rolling shutter misplaces by up to
    # this much stays inside that range, a small target darker (brighter) than everything there does not (0: the
    # model's own pixel)
    tolerance: int = 1
    # [px] around foreground the variance learns at the foreground's rate too: a small target's rim and blur, under
    # the threshold, would otherwise feed the variance where the target stands, and a slow target would raise its own
    # threshold out of reach (0: only the foreground itself). The mean learns there at its usual rate, so a change
    # that is not a target (a crown's sway) is learnt as fast as before
    guard: int = 3
    # the faint-target channel: the residual shrunk and smoothed at the drone's sizes (FaintConfig)
    faint: FaintConfig = FaintConfig()


@dataclass(frozen=True)
class Proposal:
    u: float  # centroid of the pixels weighed by the share of each the target covers (_proposal) [px]
    v: float  # [px]
    x: int  # box left [px]
    y: int  # box top [px]
    width: int  # [px]
    height: int  # [px]
    area: int  # foreground pixels [px]
    contrast: float  # peak |frame - background| [grey levels]
    # [grey levels px] sum of |frame - background| over the blob. mass / contrast is the area the blob would fill at
    # its peak contrast: as a blurred target fades, the threshold cuts its foreground narrower, and this much less
    # (tracks.py's flapping cue)
    mass: float
    within_change: bool = False  # found inside a larger change that was discarded (see the module docstring)
    darker: bool = True  # darker than the background model (its contrast summed with its sign)


@dataclass
class Work:
    """What the proposal stage did in one frame, in units that do not depend on the machine's load."""

    blobs: int = 0  # connected foreground blobs
    examined: int = 0  # local-contrast tests run (BackgroundConfig.max_examined)
    blobs_dropped: int = 0  # target-shaped blobs and small objects inside changes left unexamined: over the budget
    # [px] read by the searches inside discarded changes, each box with its margin
    # (BackgroundConfig.change_search_budget)
    change_pixels: int = 0
    changes_searched: int = 0  # discarded changes searched (BackgroundConfig.max_changes)
    changes_skipped: int = 0  # discarded changes not searched: in no gate that takes what they hold, over budget
    gated: int = 0  # local-contrast tests spent inside the gates of existing tracks (first, whatever their contrast)
    test_pixels: int = 0  # [px] the frame read by those tests (BackgroundConfig.max_test_pixels)
    residual_px: float = 0.0  # [px] the residual alignment's correction of the warp (0: none believed)
    faint_blobs: int = 0  # blobs of the faint-target channel (FaintConfig), all levels
    # target-shaped blobs not proposed because they touch a pixel the model does not judge yet (the strip the pan
    # has just revealed) or the frame's border: only part of the object is foreground, so its centroid is biased
    blobs_cut: int = 0
    # [px] full-resolution pixels read to refine blobs found at the model's scale (BackgroundConfig.scale): a few
    # pixels around each blob examined, so bounded by the tests' budget
    refined_pixels: int = 0
    # [px] the model's pixels (the frame's over BackgroundConfig.scale^2): what each per-pixel step (warp, compare,
    # learn) touches, whatever the frame shows
    model_pixels: int = 0


class PanningBackground:
    def __init__(self, config: BackgroundConfig = BackgroundConfig()) -> None:
        self.config = config
        self._mean: np.ndarray | None = None  # (H, W) float32 [grey levels], in the current frame's pixels
        self._var: np.ndarray | None = None  # [grey levels^2]
        self._seen: np.ndarray | None = None  # (H, W) uint8: frames each pixel's model has seen (0: none, saturates)
        self._small: np.ndarray | None = None  # the mean shrunk ALIGN_SCALE times, for the residual alignment
        self._initial_var: np.ndarray | None = None  # (H, W) the variance of a pixel just come into view
        self.foreground: np.ndarray | None = None  # (H, W) bool: the last frame's foreground, for diagnostics
        self._cut: np.ndarray | None = None  # (H, W) uint8 of the model: nonzero where a blob was not proposed
        self.work = Work()  # of the last frame
        self._faint_var: dict[int, np.ndarray] = {}  # level -> the variance of its response, in its pixels
        self._faint_frames = 0  # frames the faint channel has learnt from since the model started
        self.seconds: dict[str, float] = {}  # process time per stage of the last frame [s] (the benches')

    def reset(self) -> None:
        self._mean = self._var = self._seen = self._small = self.foreground = self._cut = None
        self._faint_var = {}

    def unproposable(self, boxes: np.ndarray) -> np.ndarray:
        """(n,) bool: which boxes (n, 4) (u, v, width, height) [px, centred] of the last frame no blob could have been
        proposed in: they reach past the frame or touch a pixel not judged yet (what _blobs leaves out: only part of
        an object is foreground there). All False before a frame."""
        out = np.zeros(len(boxes), bool)
        if self._cut is None:
            return out
        s = max(int(self.config.scale), 1)
        h, w = self._cut.shape
        for k, (u, v, bw, bh) in enumerate(np.asarray(boxes, float)):
            x0, y0, x1, y1 = (u - bw / 2) / s, (v - bh / 2) / s, (u + bw / 2) / s, (v + bh / 2) / s
            if x0 < 0 or y0 < 0 or x1 >= w or y1 >= h:
                out[k] = True
            else:
                out[k] = bool(self._cut[int(y0):int(y1) + 1, int(x0):int(x1) + 1].any())
        return out

    def apply(self, gray: np.ndarray, warp: Warp | None, gates: np.ndarray | None = None,
              held: np.ndarray | None = None) -> list[Proposal]:
        """Warp the model by `warp` (previous frame -> this one; None: the view jumped, start over), align it to the
        frame, find this frame's proposals and learn from it. `gates` (n, 3) or (n, 4): (u, v, radius) [px] around
        where existing tracks are expected, blobs there examined first; the 4th column nonzero where the track takes
        proposals found inside a change (tracks.TrackerConfig.within_change_min_hits): only discarded changes that
        reach such a gate are searched, since what is found elsewhere is never used. `held` (n, 4): boxes (x0, y0,
        x1, y1) [px, x1 and y1 past the box] where a reported target is expected: its foreground there and its rim
        are held out of the model's learning (_held), the boxes out of the residual alignment (no background)."""
        c = self.config
        clock = _Clock()
        gray = np.ascontiguousarray(gray)
        h, w = gray.shape
        s = max(int(c.scale), 1)
        shrunk = gray if s == 1 else cv2.resize(gray, (w // s, h // s), interpolation=cv2.INTER_AREA)
        frame = shrunk.astype(np.float32)
        self.work = Work()
        small = cv2.resize(shrunk, (w // ALIGN_SCALE, h // ALIGN_SCALE), interpolation=cv2.INTER_AREA)
        small = small.astype(np.float32)
        if self._mean is None or warp is None or self._mean.shape != frame.shape:
            self._initial_var = np.full_like(frame, c.initial_sigma ** 2)
            self._mean, self._var = frame, self._initial_var.copy()
            self._seen = np.ones(frame.shape, np.uint8)
            self._small = small
            self._faint_var, self._faint_frames = {}, 0
            self.foreground = self._cut = None
            self.seconds = clock.stages
            return []
        if c.align.enabled and warp.turn is not None:
            warp, self.work.residual_px = residual_alignment(self._small, small, warp, c.align, held)
        clock.lap("align")
        mean = warp.apply_shrunk(self._mean, s, cv2.INTER_LINEAR, cv2.BORDER_REPLICATE)
        var = warp.apply_shrunk(self._var, s, cv2.INTER_LINEAR, cv2.BORDER_REPLICATE)
        seen = warp.apply_shrunk(self._seen, s, cv2.INTER_NEAREST, cv2.BORDER_CONSTANT, 0)  # 0: revealed by the pan
        clock.lap("warp")
        fresh = cv2.compare(seen, 0, cv2.CMP_EQ)  # 255 where revealed by the pan
        mean = cv2.copyTo(frame, fresh, mean)
        var = cv2.copyTo(self._initial_var, fresh, var)
        judged = cv2.compare(seen, c.warmup - 1, cv2.CMP_GT)
        # 255 next to (or on) a pixel not judged, and along the frame's border: a blob there may go on where nothing
        # is judged, so what is foreground is part of an object
        cut = cv2.dilate(cv2.bitwise_not(judged), _square(3), borderType=cv2.BORDER_CONSTANT, borderValue=255)
        self._cut = cut
        gain = _gain(frame, mean, judged)
        if gain != 1.0:
            mean *= np.float32(gain)
        diff = cv2.subtract(frame, mean)
        outside = _outside_range(frame, mean, c.tolerance) if c.tolerance > 0 else diff
        d2 = cv2.multiply(outside, outside)
        thr2 = cv2.max(var * np.float32(c.k_sigma ** 2), float(c.floor ** 2))
        fg = cv2.bitwise_and(cv2.compare(d2, thr2, cv2.CMP_GT), judged)  # 255: foreground
        foreground = cv2.bitwise_and(fg, 1).view(bool)
        self.foreground = foreground
        clock.lap("foreground")
        faint = self._faint_blobs(outside, judged, fresh, warp) if c.faint.levels else []
        clock.lap("faint")
        made: list[Proposal] = []
        full = _FullRes(gray, mean, thr2, diff, cut, s, c.tolerance)
        proposals = _blobs(foreground, full, c, self.work, gates, faint, clock, made)
        self.work.refined_pixels, self.work.model_pixels = full.pixels, int(frame.size)
        for p in made:  # the model learns at the foreground's rate under a faint proposal, as under a blob
            fg[p.y // s:-(-(p.y + p.height) // s), p.x // s:-(-(p.x + p.width) // s)] = 255
        guard = -(-c.guard // s)  # [model px]
        slow = cv2.dilate(fg, _square(2 * guard + 1)) if guard > 0 else fg
        still_mean, still_var = _held(fg, held, s, -(-(c.tolerance + 1) // s), guard)
        bg = cv2.bitwise_not(fg if still_mean is None else cv2.bitwise_or(fg, still_mean))
        cv2.accumulateWeighted(frame, mean, c.alpha, mask=bg)
        moving = fg if still_mean is None else cv2.bitwise_and(fg, cv2.bitwise_not(still_mean))
        cv2.accumulateWeighted(frame, mean, c.alpha_foreground, mask=moving)
        bg = cv2.bitwise_not(slow if still_var is None else cv2.bitwise_or(slow, still_var))
        if still_var is not None:
            slow = cv2.bitwise_and(slow, cv2.bitwise_not(still_var))
        cv2.min(d2, thr2 * np.float32(4.0), dst=d2)
        cv2.accumulateWeighted(d2, var, c.alpha_variance, mask=bg)
        cv2.accumulateWeighted(d2, var, c.alpha_variance * c.alpha_foreground / c.alpha, mask=slow)
        cv2.add(seen, 1, dst=seen)  # saturates at 255
        self._mean, self._var, self._seen = mean, var, seen
        self._small = cv2.resize(mean, (w // ALIGN_SCALE, h // ALIGN_SCALE), interpolation=cv2.INTER_AREA)
        clock.lap("learn")
        self.seconds = clock.stages
        return proposals

    def _faint_blobs(self, outside: np.ndarray, judged: np.ndarray, fresh: np.ndarray,
                     warp: Warp) -> list[FaintBlob]:
        """The faint-target channel (FaintConfig) at each of its levels: the blobs of its response, strongest first,
        each with its full-resolution box."""
        fc = self.config.faint
        h, w = outside.shape
        model = max(int(self.config.scale), 1)
        out: list[FaintBlob] = []
        for level in fc.levels:
            s = max(2 ** level // model, 1)  # the model's image shrunk this many times: the frame 2**level times
            size = (w // s, h // s)
            response = cv2.GaussianBlur(cv2.resize(outside, size, interpolation=cv2.INTER_AREA), (3, 3), 0)
            ok = cv2.compare(cv2.resize(judged, size, interpolation=cv2.INTER_AREA), 255, cv2.CMP_EQ)
            new = cv2.compare(cv2.resize(fresh, size, interpolation=cv2.INTER_AREA), 0, cv2.CMP_GT)
            var = self._faint_var.get(level)
            if var is None or var.shape != response.shape[:2]:
                var = np.full(response.shape, fc.initial_sigma ** 2, np.float32)
            else:
                var = warp.apply_shrunk(var, s * model, cv2.INTER_LINEAR, cv2.BORDER_REPLICATE)
                var[new != 0] = _typical(var, ok, fc.initial_sigma ** 2)
            r2 = cv2.multiply(response, response)
            thr2 = cv2.max(var * np.float32(fc.k_sigma ** 2), float(fc.floor ** 2))
            hot = cv2.bitwise_and(cv2.compare(r2, thr2, cv2.CMP_GT), ok)
            out.extend(_faint_components(hot, response, r2 / thr2, s * model, fc.max_blobs))
            slow = cv2.dilate(hot, _square(3))
            cv2.min(r2, thr2 * np.float32(4.0), dst=r2)
            a = max(self.config.alpha_variance, 1.0 / (self._faint_frames + 2))  # a running mean at first
            cv2.accumulateWeighted(r2, var, a, mask=cv2.bitwise_not(slow))
            cv2.accumulateWeighted(r2, var, a * self.config.alpha_foreground / self.config.alpha, mask=slow)
            self._faint_var[level] = var
        self._faint_frames += 1
        return out


@dataclass(frozen=True)
class FaintBlob:
    """A blob of the faint-target channel: its box at full resolution [px], where its response peaks, how far
    beyond its threshold (response^2 / threshold^2 at the peak), and its side (darker than the model)."""

    x: int
    y: int
    width: int
    height: int
    u: float
    v: float
    strength: float
    darker: bool


def _faint_components(hot: np.ndarray, response: np.ndarray, ratio: np.ndarray, scale: int,
                      limit: int) -> list[FaintBlob]:
    """The connected blobs of one level's `hot` mask (255 where the response is beyond its threshold), the
    strongest `limit` of them, with their boxes grown by one shrunk pixel and taken to full resolution (`scale`: the
    frame's pixels per pixel of `hot`)."""
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(hot, connectivity=8)
    if n <= 1:
        return []
    on = np.flatnonzero(hot)
    lab = labels.ravel()[on]
    by_label = np.argsort(lab, kind="stable")
    starts = np.searchsorted(lab[by_label], np.arange(1, n))
    peak = np.concatenate([[0.0], np.maximum.reduceat(ratio.ravel()[on][by_label], starts)])
    signed = np.bincount(lab, weights=response.ravel()[on], minlength=n)
    order = 1 + np.argsort(-peak[1:])[:limit]
    hh, ww = hot.shape
    out = []
    for i in order:
        bx, by, bw, bh = (int(v) for v in stats[i, :4])
        x0, y0 = max(bx - 1, 0) * scale, max(by - 1, 0) * scale
        x1, y1 = min(bx + bw + 1, ww) * scale, min(by + bh + 1, hh) * scale
        cu, cv = centroids[i]
        out.append(FaintBlob(x0, y0, x1 - x0, y1 - y0, (cu + 0.5) * scale - 0.5, (cv + 0.5) * scale - 0.5,
                             float(peak[i]), bool(signed[i] < 0.0)))
    return out


def _typical(var: np.ndarray, ok: np.ndarray, least: float) -> float:
    """The variance a response just come into view starts at: twice the median of the judged ones (a sparse grid),
    at least `least`."""
    v, j = var[::4, ::4], ok[::4, ::4]
    values = v[j != 0]
    return max(2.0 * float(np.median(values)), least) if len(values) >= 50 else least


class _Clock:
    """Process time per stage of one frame [s], for the benches (a figure of the machine's load, never a verdict)."""

    def __init__(self) -> None:
        self.stages: dict[str, float] = {}
        self._last = time.process_time()

    def lap(self, stage: str) -> None:
        now = time.process_time()
        self.stages[stage] = self.stages.get(stage, 0.0) + now - self._last
        self._last = now


def _held(fg: np.ndarray, held: np.ndarray | None, scale: int, rim: int,
          guard: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Selective update where a target the detector reports is expected (the `held` boxes: x0, y0, x1, y1 in the
    frame's pixels): the model keeps what it knew behind the target. Over the target's foreground there and its rim
    of `rim` model pixels the mean does not learn (at the foreground's rate a hovering drone's own grey levels
    reached the model's range in 5 s; its soft rim under the threshold, learnt at the usual rate, puts them inside
    it within the comparison's `tolerance`), and within `guard` of it the variance does not (at the foreground's
    rate the target's residual, capped at twice the threshold, raised the variance, and the threshold with it,
    several percent a frame). Only the target's own pixels are held, not the box: pixels it has left learn as any
    (the mean there is what stood behind it, so it leaves no ghost), and only reported targets: clutter that is not
    is learnt as before. Returns the masks (255: held) where the mean and the variance do not learn (None, None:
    no box)."""
    if held is None or not len(held):
        return None, None
    boxes = np.zeros(fg.shape, np.uint8)
    h, w = fg.shape
    for x0, y0, x1, y1 in np.asarray(held, float):
        c0, r0 = max(int(x0 // scale), 0), max(int(y0 // scale), 0)
        c1, r1 = min(int(-(-x1 // scale)), w), min(int(-(-y1 // scale)), h)
        if c1 > c0 and r1 > r0:
            boxes[r0:r1, c0:c1] = 255
    target = cv2.bitwise_and(fg, boxes)
    return cv2.dilate(target, _square(2 * rim + 1)), cv2.dilate(target, _square(2 * guard + 1))


def _outside_range(frame: np.ndarray, mean: np.ndarray, radius: int) -> np.ndarray:
    """How far each pixel of the frame lies outside the range of the model over the (2 radius + 1) square around
    it [grey levels]: frame - max where brighter than all of it, frame - min where darker, 0 inside."""
    element = _square(2 * radius + 1)
    inside = cv2.min(cv2.max(frame, cv2.erode(mean, element)), cv2.dilate(mean, element))  # frame clipped to it
    return cv2.subtract(frame, inside)


def _gain(frame: np.ndarray, mean: np.ndarray, judged: np.ndarray) -> float:
    """Exposure change between the model and this frame (auto-exposure, a cloud over the sun): the
    median brightness ratio over a sparse grid of judged pixels (judged: nonzero where judged)."""
    f, m, j = frame[::8, ::8], mean[::8, ::8], judged[::8, ::8]
    ok = (j != 0) & (m > 8.0)
    if np.count_nonzero(ok) < 50:
        return 1.0
    return float(np.clip(np.median(f[ok] / m[ok]), 0.7, 1.4))


def _local_contrast(gray: np.ndarray, p: Proposal, window: np.ndarray) -> float:
    """How much one blob stands out of its surroundings in the frame alone [grey levels] (_local_contrasts)."""
    rr, cc = window.nonzero()
    return float(_local_contrasts(gray, np.array([[p.x, p.y, p.width, p.height]]), np.array([p.darker]),
                                  np.zeros(len(rr), np.intp), p.y + rr, p.x + cc)[0])


def _local_contrasts(gray: np.ndarray, boxes: np.ndarray, darker: np.ndarray, blob: np.ndarray, rows: np.ndarray,
                     cols: np.ndarray) -> np.ndarray:
    """(n,) how much each of n blobs stands out of its surroundings in the frame alone [grey levels]: the median over
    its pixels of the black-hat (a blob darker than the model) or the top-hat (brighter), with a square element a
    little larger than the blob (a median, because a staircase edge has single pixels that a maximum would pick).
    Large blobs are judged at a reduced scale, so the element stays small (square: separable, fast). `boxes` (n, 4)
    x, y, width, height [px]; the blobs' pixels `rows`, `cols` [px], blob after blob (`blob`: 0..n-1, ascending).

    The blobs judged at full resolution are filtered together: those of one element and side side by side in one
    strip, each its frame around it (_contrast_boxes), apart by the element's reach and the gaps neutral to each step
    (0 before a dilation, 255 before an erosion), so that each blob's hat is the one its own patch would give, and a
    frame's tests cost a few filter calls per element size instead of one per blob."""
    n = len(boxes)
    out = np.zeros(n)
    if n == 0:
        return out
    x0, y0, x1, y1, scale, size = _contrast_boxes(boxes, gray.shape)
    side = size | 1
    small = scale == 1
    if not small.all():  # a few large blobs a frame, each its own shrunk patch
        starts = np.searchsorted(blob, np.arange(n + 1)).tolist()
        for k in np.flatnonzero(~small).tolist():
            bx0, by0, bx1, by1, f = int(x0[k]), int(y0[k]), int(x1[k]), int(y1[k]), int(scale[k])
            mask = np.zeros((by1 - by0, bx1 - bx0), np.uint8)
            mask[rows[starts[k]:starts[k + 1]] - by0, cols[starts[k]:starts[k + 1]] - bx0] = 1
            roi = cv2.resize(gray[by0:by1, bx0:bx1], ((bx1 - bx0) // f, (by1 - by0) // f), interpolation=cv2.INTER_AREA)
            mask = cv2.resize(mask, roi.shape[::-1], interpolation=cv2.INTER_NEAREST).view(bool)
            if mask.any():
                operation = cv2.MORPH_BLACKHAT if darker[k] else cv2.MORPH_TOPHAT
                hat = cv2.morphologyEx(roi, operation, _square(int(side[k])))
                out[k] = _median(hat[mask])
    order = np.flatnonzero(small)
    if len(order) == 0:
        return out
    # the strips: one per (element, side), their patches left to right, each followed by a gap of the element's reach
    order = order[np.lexsort((~darker[order], side[order]))]
    ww, hh = (x1 - x0)[order], (y1 - y0)[order]
    reach = (side[order] - 1) // 2
    left = np.zeros(len(order), np.int64)
    np.cumsum((ww + reach)[:-1], out=left[1:])  # each patch's column in the canvas
    columns = int(left[-1] + ww[-1] + reach[-1])
    canvas = np.empty((int(hh.max()), columns), np.uint8)
    hats = np.zeros_like(canvas)
    tall = np.zeros(2 * len(order), np.int64)
    tall[::2] = hh
    wide = np.empty(2 * len(order), np.int64)
    wide[::2], wide[1::2] = ww, reach
    height_at = np.repeat(tall, wide)  # [px] of each canvas column that is a patch (0: a gap)
    for k, c0, w, h in zip(order.tolist(), left.tolist(), ww.tolist(), hh.tolist(), strict=True):
        canvas[:h, c0:c0 + w] = gray[y0[k]:y0[k] + h, x0[k]:x0[k] + w]
    key = (side[order] * 2 + darker[order]).tolist()
    first = [j for j in range(len(order)) if j == 0 or key[j] != key[j - 1]]
    rows_of = np.arange(canvas.shape[0])[:, None]
    for j0, j1 in zip(first, first[1:] + [len(order)], strict=True):
        a, b = int(left[j0]), int(left[j1]) if j1 < len(order) else columns
        height = int(hh[j0:j1].max())
        outside = rows_of[:height] >= height_at[a:b]
        strip = canvas[:height, a:b]
        element = _square(int(side[order[j0]]))
        if darker[order[j0]]:  # the closing: a dilation then an erosion
            strip[outside] = 0
            step = cv2.dilate(strip, element)
            step[outside] = 255
            hats[:height, a:b] = cv2.subtract(cv2.erode(step, element), strip)
        else:  # the opening: an erosion then a dilation
            strip[outside] = 255
            step = cv2.erode(strip, element)
            step[outside] = 0
            hats[:height, a:b] = cv2.subtract(strip, cv2.dilate(step, element))
    place = np.zeros(n, np.int64)
    place[order] = np.arange(len(order))
    pixels = np.flatnonzero(small[blob])
    at = place[blob[pixels]]
    values = hats[rows[pixels] - y0[order][at], cols[pixels] - x0[order][at] + left[at]]
    out[order] = _medians(values, at, len(order))
    return out


def _medians(values: np.ndarray, group: np.ndarray, n: int) -> np.ndarray:
    """(n,) the median of each group's values (group: 0..n-1 per value, each group at least one), as _median."""
    order = np.lexsort((values, group))
    v = values[order].astype(np.float64)
    counts = np.bincount(group, minlength=n)
    mid = np.concatenate([[0], np.cumsum(counts)[:-1]]) + counts // 2
    return np.where(counts % 2 == 1, v[mid], 0.5 * (v[mid - 1] + v[mid]))


def _contrast_boxes(boxes: np.ndarray, shape: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """The part of the frame the local-contrast test of each blob with these boxes (n, 4: x, y, width, height) reads
    (x0, y0, x1, y1), the scale it is judged at and its element's side there, each (n,)."""
    x, y, width, height = (np.asarray(boxes, np.int64).reshape(-1, 4)[:, k] for k in range(4))
    longest = np.maximum(width, height)
    scale = np.maximum(1, (longest + 4) // 12)
    size = (longest + 4) // scale
    # a closing (dilate, then erode) at a pixel reads the frame within twice the element's half side of it, so at
    # full resolution that margin gives the hat over the blob exactly, as the whole frame's would; a blob judged at a
    # reduced scale keeps a margin of twice the element, a multiple of the scale, so that its shrunk grid is the one
    # the test was chosen on
    pad = np.where(scale == 1, (size | 1) - 1, 2 * size * scale)
    h, w = shape[:2]
    return (np.maximum(x - pad, 0), np.maximum(y - pad, 0), np.minimum(x + width + pad, w),
            np.minimum(y + height + pad, h), scale, size)


@functools.lru_cache(maxsize=64)
def _square(side: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_RECT, (side, side))


def _median(values: np.ndarray) -> float:
    """np.median of a small array, without its generic overhead (it dominated a flooded frame's cost)."""
    v = np.sort(values, axis=None)
    n = len(v)
    return float(v[n // 2]) if n % 2 else 0.5 * (float(v[n // 2 - 1]) + float(v[n // 2]))


def _blobs(foreground: np.ndarray, full: _FullRes, c: BackgroundConfig, work: Work, gates: np.ndarray | None = None,
           faint: list[FaintBlob] | None = None, clock: _Clock | None = None,
           faint_made: list[Proposal] | None = None) -> list[Proposal]:
    """The frame's proposals within its budget: a blob, or an object found inside a change, with a pixel where `cut` is
    nonzero (next to a pixel not judged, or on the frame's border) is no proposal: it may be only part of an object,
    and its centroid would be biased towards the judged side. Blob shapes are judged on their stats all at once; the
    local contrast test (the costly step) runs on at most `max_examined` blobs: those inside the gates of existing
    tracks first (the frame's own, then the faint channel's, then what is inside the discarded changes that reach
    the gate of a track that takes such proposals), then the strongest faint blobs (FaintConfig.reserve tests), the
    frame's own blobs in falling mean contrast, then the rest of the faint blobs. A faint blob where a proposal
    already stands is not examined again. The faint channel's proposals are also appended to `faint_made`.
    `foreground` and `full`'s model are at the model's scale; blobs are shaped, gated and budgeted by their boxes in
    the frame's pixels, and each one examined is refined at full resolution (_FullRes.refine)."""
    clock = clock or _Clock()
    faint = faint or []
    work.faint_blobs = len(faint)
    n, labels, stats, centroids, (py, px, lab) = _label(foreground.view(np.uint8))
    work.blobs = n - 1
    index = np.arange(1, n)
    x, y, w, h, area = (stats[1:, k].astype(np.int64) for k in range(5))
    sc = _at_scale(c, full.s)
    big = area >= sc.min_area
    target = big & _target_shaped(w, h, area, sc)
    partial = np.zeros(n, bool)  # [label] a pixel where `cut` is nonzero
    partial[lab[full.cut[py, px] != 0]] = True
    shaped = target & ~partial[1:]
    work.blobs_cut = int(np.count_nonzero(target & partial[1:]))
    gated = _in_gates(full.centres(centroids[1:]), gates)
    # the mass of each blob from its own pixels only: a flood costs its pixels
    mass = np.bincount(lab, weights=np.abs(full.diff[py, px]), minlength=n)[1:]
    order = np.lexsort((-(mass / np.maximum(area, 1)), ~gated))  # gated first, then falling mean contrast
    candidates = index[order][shaped[order]]
    first = int(np.count_nonzero(gated[candidates - 1]))
    discarded = index[big & ~target]
    pad = 2 * c.change_element  # the margin the search reads on both sides of the box
    boxes = (w * full.s + pad) * (h * full.s + pad)  # [px of the frame] what a search of each blob reads
    boxes = boxes[big & ~target]
    reach = _boxes_in_gates(full.boxes(stats[discarded]), _taking_within(gates), (full.h, full.w))
    changes = np.lexsort((boxes, ~reach))[:int(np.count_nonzero(reach))]  # those reaching a gate, smallest first
    work.changes_skipped = len(discarded) - len(changes)  # what is found there no track would take
    faint_boxes = np.array([[b.x, b.y, b.width, b.height] for b in faint], float).reshape(-1, 4)
    faint_gated = _in_gates(np.array([[b.u, b.v] for b in faint]).reshape(-1, 2), gates)
    faint_order = np.argsort(~faint_gated, kind="stable")  # gated first, each part in falling strength
    rows = stats.tolist()  # a blob's box as plain ints: each test's arithmetic on numpy scalars cost more
    budget, out = Budget(c.max_examined, c.change_search_budget, c.max_test_pixels), []
    clock.lap("blobs")

    def examine(group: np.ndarray) -> None:
        out.extend(p for _, p in _examine(labels, group, rows, full, c, budget, gated) if p is not None)
        clock.lap("blobs")

    faint_done = np.zeros(len(faint), bool)

    def examine_faint(group: np.ndarray, tests: int | None = None) -> None:
        """Examines the group's faint blobs not yet dealt with, in order, at most `tests` of them (None: while the
        budget lasts); one where a proposal already stands is dealt with unexamined."""
        taken = _covered(faint_boxes, np.array([[p.u, p.v] for p in out]))
        made: list[Proposal] = []
        stop = budget.size if tests is None else min(budget.tests + tests, budget.size)
        for k in group:
            b = faint[k]
            if faint_done[k]:
                continue
            if not (taken[k] or any(b.x <= p.u < b.x + b.width and b.y <= p.v < b.y + b.height for p in made)):
                if budget.tests >= stop:
                    break
                budget.gated += bool(faint_gated[k])
                p = _faint_proposal(b, full, c, budget)
                if p is not None:
                    made.append(p)
            faint_done[k] = True
        out.extend(made)
        if faint_made is not None:
            faint_made.extend(made)
        clock.lap("faint")

    def search(group: np.ndarray) -> None:
        for k, j in enumerate(group):
            if budget.spent or k >= c.max_changes:
                work.changes_skipped += len(group) - k  # nothing left to examine what the search would find
                return
            if boxes[j] > budget.pixels:
                work.changes_skipped += 1
                continue
            budget.pixels -= int(boxes[j])
            work.change_pixels += int(boxes[j])
            work.changes_searched += 1
            out.extend(_within_change(labels, int(discarded[j]), rows[discarded[j]], full, c, budget))
        clock.lap("changes")

    n_faint_gated = int(np.count_nonzero(faint_gated))
    examine(candidates[:first])
    examine_faint(faint_order[:n_faint_gated])
    search(changes)
    # the reserve goes to faint blobs that hold none of the frame's own blobs (those are examined as they are)
    alone = ~_covered(faint_boxes, full.centres(centroids[candidates[first:]]))
    examine_faint(faint_order[alone[faint_order]], c.faint.reserve)
    examine(candidates[first:])
    examine_faint(faint_order)
    work.examined, work.gated, work.test_pixels = budget.tests, budget.gated, budget.test_pixels
    work.blobs_dropped = (len(candidates) - budget.own + budget.within_dropped
                          + len(faint) - int(np.count_nonzero(faint_done)))
    return out


# [-] the largest share of the frame's pixels in the foreground whose blobs' stats are summed over its own pixels
# (_label); a denser foreground (a flood) takes OpenCV's stats pass over the whole frame, which costs the same
# whatever the frame holds: on the shared machine at 1280x720 that pass took 7-9 ms, the sums 1.6 ms over 11 000
# foreground pixels and 43 ms over 700 000
SPARSE_FOREGROUND = 0.04


def _label(mask: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
    """The 8-connected blobs of mask (uint8, nonzero: foreground) as cv2.connectedComponentsWithStats gives them (n,
    labels, stats, centroids), and the foreground's pixels (rows, columns, labels) in raster order. OpenCV's stats
    pass reads every pixel of the frame, the background's too (its label 0 gets stats of its own); a sparse
    foreground's stats are summed over its own pixels instead, the same numbers."""
    points = cv2.findNonZero(mask)
    if points is None or len(points) > SPARSE_FOREGROUND * mask.size:
        n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=cv2.CV_32S)
        py, px = np.nonzero(mask)
        return n, labels, stats, centroids, (py, px, labels[py, px])
    n, labels = cv2.connectedComponents(mask, connectivity=8, ltype=cv2.CV_32S)
    points = points.reshape(-1, 2)  # (x, y) per pixel
    px, py = points[:, 0], points[:, 1]
    lab = labels[py, px]
    area = np.bincount(lab, minlength=n)
    low, high = np.full((2, n), np.iinfo(np.int32).max, np.int32), np.full((2, n), -1, np.int32)
    for k, v in enumerate((px, py)):
        np.minimum.at(low[k], lab, v)
        np.maximum.at(high[k], lab, v)
    stats = np.zeros((n, 5), np.int32)
    stats[1:, :2], stats[1:, 2:4], stats[:, 4] = low[:, 1:].T, (high - low + 1)[:, 1:].T, area
    centroids = np.zeros((n, 2))
    centroids[1:] = np.column_stack([np.bincount(lab, weights=v, minlength=n)[1:] for v in (px, py)]) / area[1:, None]
    return n, labels, stats, centroids, (py, px, lab)


def _covered(boxes: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """(n,) bool: the boxes (x, y, w, h) that hold any of the points uv (m, 2)."""
    if len(boxes) == 0 or len(uv) == 0:
        return np.zeros(len(boxes), bool)
    x, y, w, h = (boxes[:, k, None] for k in range(4))
    return np.any((x <= uv[None, :, 0]) & (uv[None, :, 0] < x + w) & (y <= uv[None, :, 1]) & (uv[None, :, 1] < y + h),
                  axis=1)


def _taking_within(gates: np.ndarray | None) -> np.ndarray | None:
    """The gates of tracks that take proposals found inside a change (a 4th column, nonzero)."""
    if gates is None or gates.ndim != 2 or gates.shape[1] < 4:
        return None
    return gates[gates[:, 3] != 0]


def _faint_proposal(b: FaintBlob, full: _FullRes, c: BackgroundConfig, budget: Budget) -> Proposal | None:
    """A faint blob's proposal: the full-resolution pixels of its box that differ from the model by the faint
    channel's `pixel_floor` on the blob's side, if they are target shaped and stand out of the frame by its
    `local_contrast` (a test of the budget's)."""
    roi = full.diff_roi(b.x, b.y, b.x + b.width, b.y + b.height)
    window = (roi < -c.faint.pixel_floor) if b.darker else (roi > c.faint.pixel_floor)
    rows, cols = np.flatnonzero(window.any(axis=1)), np.flatnonzero(window.any(axis=0))
    if len(rows) == 0:
        return None
    window = window[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
    area = int(np.count_nonzero(window))
    bh, bw = window.shape
    x, y = b.x + int(cols[0]), b.y + int(rows[0])
    if area < c.min_area or not _shaped(bw, bh, area, c) or full.cut_roi(x, y, x + bw, y + bh)[window].any():
        return None
    if not budget.take(np.array([x, y, bw, bh]), full.gray.shape):
        return None
    rr, cc = window.nonzero()
    return _tested(full.gray, np.array([[x, y, bw, bh]]), np.zeros(len(rr), np.intp), y + rr, x + cc,
                   full.diff_roi(x, y, x + bw, y + bh)[rr, cc], c.faint.local_contrast, darker=b.darker)[0]


class Budget:
    """What is left of one frame's budget: `size` local-contrast tests reading at most `test_pixels_cap` px of the
    frame, and `pixels` of change to search."""

    def __init__(self, size: int, pixels: int, test_pixels_cap: int = 10 ** 12) -> None:
        self.size, self.tests, self.gated, self.within, self.within_dropped = size, 0, 0, 0, 0
        self.own = 0  # the frame's own blobs examined
        self.pixels = pixels  # [px] of discarded changes' boxes left to search
        self.test_pixels, self._test_pixels_cap = 0, test_pixels_cap  # [px] read by the tests so far, at most

    def take(self, boxes: np.ndarray, shape: tuple[int, ...]) -> int:
        """Local-contrast tests of the blobs with these boxes (n, 4: x, y, width, height [px]) in their order, while
        the tests and their pixels allow: how many are taken (the first ones). Once one is not, no more tests this
        frame (it and the rest are dropped in their order)."""
        boxes = np.asarray(boxes).reshape(-1, 4)
        x0, y0, x1, y1, _, _ = _contrast_boxes(boxes[:self.left], shape)
        reads = self.test_pixels + np.cumsum((x1 - x0) * (y1 - y0))
        taken = int(np.searchsorted(reads, self._test_pixels_cap, side="right"))
        if taken < len(boxes):
            self.size = self.tests + taken  # spent
        if taken:
            self.tests += taken
            self.test_pixels = int(reads[taken - 1])
        return taken

    @property
    def left(self) -> int:
        return max(self.size - self.tests, 0)

    @property
    def spent(self) -> bool:
        return self.tests >= self.size


def _examine(labels: np.ndarray, group: np.ndarray, rows: list[list[int]], full: _FullRes, c: BackgroundConfig,
             budget: Budget, gated: np.ndarray) -> list[tuple[int, Proposal | None]]:
    """The blobs of `group` (labels, in order; `rows` every label's stats, `gated` (n - 1,) whether each is in a
    track's gate) that the budget takes, each with its proposal, refined at full resolution, if it is target shaped
    there and passes the local-contrast test (None if not). Their proposals and tests are worked out together
    (_proposals, _local_contrasts)."""
    group = group[:budget.left]
    taken = budget.take(np.array([rows[i][:4] for i in group.tolist()], np.int64).reshape(-1, 4) * full.s,
                        full.gray.shape)
    group = group[:taken].tolist()
    budget.gated += int(np.count_nonzero(gated[np.asarray(group, np.intp) - 1]))
    budget.own += taken
    kept, boxes, pixels, contrasts = [], [], [], []
    for i in group:
        if full.s == 1:  # the blob's own pixels, their difference to the model taken from the frame's at once below
            bx, by, bw, bh = rows[i][:4]
            pixels.append((labels[by:by + bh, bx:bx + bw] == i).nonzero())
            boxes.append((bx, by, bw, bh))
            kept.append(i)
            continue
        window, x, y, contrast = full.refine(labels, i, rows[i])
        rr, cc = window.nonzero()
        h, w = window.shape
        if len(rr) >= c.min_area and _shaped(w, h, len(rr), c):
            kept.append(i)
            boxes.append((x, y, w, h))
            pixels.append((rr, cc))
            contrasts.append(contrast[rr, cc])
    blob, rr, cc = _gathered(boxes, pixels)
    contrast = full.diff[rr, cc] if full.s == 1 else np.concatenate(contrasts or [np.zeros(0, np.float32)])
    found = _tested(full.gray, np.array(boxes, np.int64).reshape(-1, 4), blob, rr, cc, contrast, c.min_local_contrast)
    found = dict(zip(kept, found, strict=True))
    return [(i, found.get(i)) for i in group]


def _gathered(boxes: list[tuple[int, int, int, int]],
              pixels: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Blobs' pixels, each given in its box (rows, columns from the box's corner), as one list blob after blob: the
    blob of each pixel (0..n-1), its row and column in the frame."""
    if not boxes:
        empty = np.zeros(0, np.intp)
        return empty, empty, empty
    counts = [len(r) for r, _ in pixels]
    corner = np.array(boxes, np.intp)
    blob = np.repeat(np.arange(len(boxes)), counts)
    rows = np.concatenate([r for r, _ in pixels]) + corner[blob, 1]
    cols = np.concatenate([q for _, q in pixels]) + corner[blob, 0]
    return blob, rows, cols


def _tested(gray: np.ndarray, boxes: np.ndarray, blob: np.ndarray, rows: np.ndarray, cols: np.ndarray,
            contrast: np.ndarray, least: float, within: bool = False,
            darker: bool | None = None) -> list[Proposal | None]:
    """Each blob's proposal (_proposals: boxes (n, 4), its pixels and their difference to the model) if it passes
    the local-contrast test of `least` grey levels, else None."""
    if len(boxes) == 0:
        return []
    found = _proposals(boxes, blob, rows, cols, contrast, gray[rows, cols], within, darker)
    hats = _local_contrasts(gray, boxes, np.array([p.darker for p in found]), blob, rows, cols)
    return [p if hat >= least else None for p, hat in zip(found, hats.tolist(), strict=True)]


def _in_gates(points: np.ndarray, gates: np.ndarray | None) -> np.ndarray:
    """(n,) bool: the points (n, 2) [px] inside any gate (u, v, radius). Each gate tests only the points of its own
    column (sorted by u once), so a frame of many blobs costs its blobs, not its blobs times its gates; the pairs of
    all gates are tested together."""
    inside = np.zeros(len(points), bool)
    if gates is None or len(gates) == 0 or len(points) == 0:
        return inside
    order = np.argsort(points[:, 0], kind="stable")
    u = points[order, 0]
    gu, gv, r = (np.asarray(gates[:, k], np.float64) for k in range(3))
    first = np.searchsorted(u, gu - r, "left")
    count = np.maximum(np.searchsorted(u, gu + r, "right") - first, 0)
    gate = np.repeat(np.arange(len(gates)), count)
    k = order[np.arange(int(count.sum())) + np.repeat(first - (np.cumsum(count) - count), count)]
    near = (points[k, 0] - gu[gate]) ** 2 + (points[k, 1] - gv[gate]) ** 2 <= r[gate] * r[gate]
    inside[k[near]] = True
    return inside


def _boxes_in_gates(stats: np.ndarray, gates: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray:
    """(n,) bool: the boxes (stats rows x, y, w, h, in a frame of `shape`) that hold a pixel of any gate's disc (u,
    v, radius). The discs are drawn once and summed (an integral image), each box then read at its four corners: a
    frame of many changes costs its pixels and its boxes, not its boxes times its gates. Only the part of the frame
    the discs reach is drawn and summed (a box's count there is its count in the frame)."""
    if gates is None or len(gates) == 0 or len(stats) == 0:
        return np.zeros(len(stats), bool)
    h, w = shape[:2]
    # a disc off the frame holds none of its pixels (nor fits an int)
    discs = [(int(round(gu)), int(round(gv)), int(round(r))) for gu, gv, r in gates[:, :3].tolist()
             if -r <= gu <= w + r and -r <= gv <= h + r]
    if not discs:
        return np.zeros(len(stats), bool)
    u, v, r = np.array(discs).T
    margin = 2  # [px] beyond each disc's square, so that the part's edge cuts none of a disc's pixels
    cx0, cy0 = max(int((u - r).min()) - margin, 0), max(int((v - r).min()) - margin, 0)
    cx1, cy1 = min(int((u + r).max()) + margin + 1, w), min(int((v + r).max()) + margin + 1, h)
    if cx1 <= cx0 or cy1 <= cy0:
        return np.zeros(len(stats), bool)
    part = np.zeros((cy1 - cy0, cx1 - cx0), np.uint8)
    for du, dv, dr in discs:
        cv2.circle(part, (du - cx0, dv - cy0), dr, 1, -1)
    total = cv2.integral(part)
    x0 = np.clip(stats[:, 0].astype(np.int64) - cx0, 0, cx1 - cx0)
    y0 = np.clip(stats[:, 1].astype(np.int64) - cy0, 0, cy1 - cy0)
    x1 = np.clip(stats[:, 0].astype(np.int64) + stats[:, 2] - cx0, 0, cx1 - cx0)
    y1 = np.clip(stats[:, 1].astype(np.int64) + stats[:, 3] - cy0, 0, cy1 - cy0)
    return (total[y1, x1] - total[y0, x1] - total[y1, x0] + total[y0, x0]) > 0


def _shaped(w: int, h: int, area: int, c: BackgroundConfig) -> bool:
    """_target_shaped of one blob (plain numbers: numpy's per-call cost was a tenth of a test's)."""
    compact = area <= c.compact_area or area >= c.min_fill * w * h
    return area <= c.max_area and compact and max(w, h) <= c.max_elongation * min(w, h) + 2


def _target_shaped(w, h, area, c: BackgroundConfig):
    """Not too large, no crescent, no sliver (scalars or arrays of blob stats)."""
    compact = (area <= c.compact_area) | (area >= c.min_fill * w * h)
    return (area <= c.max_area) & compact & (np.maximum(w, h) <= c.max_elongation * np.minimum(w, h) + 2)


def _proposal(window: np.ndarray, x: int, y: int, area: int, contrast: np.ndarray, frame: np.ndarray,
              within: bool = False, darker: bool | None = None) -> Proposal:
    """The blob's proposal from its window at (x, y), the frame's difference to the model over its box
    (`contrast`) and the frame's grey levels there (`frame`), both the window's shape (_proposals)."""
    rr, cc = window.nonzero()
    p = _proposals(np.array([[x, y, window.shape[1], window.shape[0]]]), np.zeros(len(rr), np.intp), y + rr, x + cc,
                   contrast[rr, cc], frame[rr, cc], within, darker)[0]
    return p if p.area == area else replace(p, area=area)


def _proposals(boxes: np.ndarray, blob: np.ndarray, rows: np.ndarray, cols: np.ndarray, contrast: np.ndarray,
               frame: np.ndarray, within: bool = False, darker: bool | None = None) -> list[Proposal]:
    """The proposals of n blobs: their boxes (n, 4: x, y, width, height [px]), their pixels blob after blob (`blob`
    0..n-1 ascending, each at least one; `rows`, `cols` in the frame [px], in raster order within each blob), the
    frame's difference to the model there (`contrast`) and its grey levels (`frame`); `darker` by the sign of each
    blob's contrast to the model unless given (inside a change: the side of the hat that found it).

    The centroid weighs each pixel by the share of it the target covers: its difference to the model over the
    difference the target's own tone (its most extreme grey level in the blob) makes against the model there. A
    target across an edge of the background (on the horizon, half on sky and half on ground) is then weighed by its
    silhouette: weighed by the difference alone, its side against the brighter background pulled the centroid
    0.7 px up (test_centroid_on_a_skyline). On an even background the two weights are proportional. The sums run
    over every blob's pixels at once (np.bincount; a blob's own numpy and OpenCV calls cost more than its pixels)."""
    n = len(boxes)
    contrast = np.asarray(contrast, np.float32)
    difference = np.abs(contrast)
    starts = np.searchsorted(blob, np.arange(n))
    if darker is None:
        dark = np.bincount(blob, weights=contrast, minlength=n) < 0.0
    else:
        dark = np.full(n, bool(darker))
    tone = np.where(dark, np.minimum.reduceat(frame, starts), np.maximum.reduceat(frame, starts)).astype(np.float32)
    full_cover = np.abs(np.subtract(frame, contrast, dtype=np.float32) - tone[blob])  # the model less the tone
    weight = difference / np.maximum(np.maximum(full_cover, difference), np.float32(1e-3))
    x, y = boxes[:, 0], boxes[:, 1]
    total = np.bincount(blob, weights=weight, minlength=n)
    u = x + np.bincount(blob, weights=weight * (cols - x[blob]), minlength=n) / total
    v = y + np.bincount(blob, weights=weight * (rows - y[blob]), minlength=n) / total
    area = np.bincount(blob, minlength=n)
    peak = np.maximum.reduceat(difference, starts)
    mass = np.bincount(blob, weights=difference, minlength=n)
    return [Proposal(pu, pv, px, py, pw, ph, a, pk, m, within, d) for pu, pv, (px, py, pw, ph), a, pk, m, d
            in zip(u.tolist(), v.tolist(), boxes.tolist(), area.tolist(), peak.tolist(), mass.tolist(), dark.tolist(),
                   strict=True)]


def _within_change(labels: np.ndarray, i: int, stat: list[int], full: _FullRes, c: BackgroundConfig,
                   budget: Budget) -> list[Proposal]:
    """The small objects of the frame inside discarded blob i: its pixels darker than their surroundings (a
    black-hat with a `change_element` square), or brighter (a top-hat), grouped, each a proposal if it is target
    shaped and passes the local contrast of its own size. Dark and bright are grouped apart: between two dark
    objects closer than the element the sky is a bright object of its own, which would join them. Their shapes are
    judged on their stats all at once; those past the budget are counted, never looped over. The search is in the
    frame's own pixels, the change's mask taken there from the model's scale."""
    x, y, w, h = (s * full.s for s in stat[:4])
    pad = c.change_element
    gray = full.gray
    hh, ww = full.h, full.w
    x0, y0, x1, y1 = max(x - pad, 0), max(y - pad, 0), min(x + w + pad, ww), min(y + h + pad, hh)
    roi = gray[y0:y1, x0:x1]
    inside = full.nearest(labels, x0, y0, x1, y1) == i
    edge = full.cut_roi(x0, y0, x1, y1) != 0
    kernel = _square(c.change_element | 1)
    out = []
    for operation in (cv2.MORPH_BLACKHAT, cv2.MORPH_TOPHAT):
        standing_out = inside & (cv2.morphologyEx(roi, operation, kernel) >= c.min_local_contrast)
        n, sub, stats, _ = cv2.connectedComponentsWithStats(standing_out.view(np.uint8), connectivity=8)
        sw, sh, area = (stats[1:, k].astype(np.int64) for k in (2, 3, 4))
        partial = np.zeros(n, bool)  # an object with a pixel where `cut` is nonzero
        partial[sub[edge]] = True
        ok = ((area >= c.min_area) & _target_shaped(sw, sh, area, c) & (np.maximum(sw, sh) < c.change_element)
              & ~partial[1:])
        found = np.flatnonzero(ok) + 1
        boxes = stats[found[:budget.left], :4].astype(np.int64) + np.array([x0, y0, 0, 0])
        taken = budget.take(boxes, gray.shape)
        budget.within_dropped += len(found) - taken
        budget.within += taken
        boxes = boxes[:taken]
        pixels = [(sub[py - y0:py - y0 + bh, px - x0:px - x0 + bw] == k).nonzero()
                  for k, (px, py, bw, bh) in zip(found[:taken].tolist(), boxes.tolist(), strict=True)]
        blob, rr, cc = _gathered(boxes.tolist(), pixels)
        contrast = full.diff[rr, cc] if full.s == 1 else np.concatenate(
            [full.diff_roi(px, py, px + bw, py + bh)[r, q] for (px, py, bw, bh), (r, q) in zip(boxes.tolist(), pixels,
                                                                                               strict=True)] or [[]])
        out.extend(p for p in _tested(gray, boxes, blob, rr, cc, contrast.astype(np.float32, copy=False),
                                      c.min_local_contrast, True, operation == cv2.MORPH_BLACKHAT) if p is not None)
    return out


def _at_scale(c: BackgroundConfig, scale: int) -> BackgroundConfig:
    """The blob-shape settings for blobs at the model's scale (areas over scale^2): a blob there is judged by them
    first, then once more on its refined pixels by the settings themselves."""
    if scale == 1:
        return c
    a = scale * scale
    return replace(c, min_area=max(c.min_area // a, 1), max_area=-(-c.max_area // a),
                   compact_area=max(c.compact_area // a, 1))


class _FullRes:
    """The frame at full resolution beside the model at 1/`s` of it: what the proposal stage reads at full resolution
    around a blob (its refinement, its local-contrast test, the search inside a change), counted in `pixels`. The
    model's mean and threshold are interpolated there (bilinear, cv2.INTER_AREA's pixel centres), the frame's
    masks taken to the nearest model pixel. At `s` 1 the model's own arrays are read as they are."""

    def __init__(self, gray: np.ndarray, mean: np.ndarray, thr2: np.ndarray, diff: np.ndarray, cut: np.ndarray,
                 s: int, tolerance: int) -> None:
        self.gray, self.mean, self.thr2, self.diff, self.cut, self.s = gray, mean, thr2, diff, cut, s
        self.tolerance = tolerance
        self.h, self.w = mean.shape[0] * s, mean.shape[1] * s  # the frame's pixels the model covers
        self.pixels = 0

    def centres(self, uv: np.ndarray) -> np.ndarray:
        """Model pixel positions (n, 2) in the frame's pixels."""
        return uv if self.s == 1 else (uv + 0.5) * self.s - 0.5

    def boxes(self, stats: np.ndarray) -> np.ndarray:
        """connectedComponentsWithStats rows (x, y, w, h, ...) at the model's scale as boxes in the frame's pixels."""
        return stats if self.s == 1 else stats[:, :4] * self.s

    def _model_roi(self, model: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
        """The model array interpolated to the frame's pixels [y0:y1, x0:x1]."""
        s = self.s
        hy0, hx0 = max(y0 // s - 1, 0), max(x0 // s - 1, 0)
        hy1, hx1 = min(-(-y1 // s) + 1, model.shape[0]), min(-(-x1 // s) + 1, model.shape[1])
        up = cv2.resize(model[hy0:hy1, hx0:hx1], ((hx1 - hx0) * s, (hy1 - hy0) * s), interpolation=cv2.INTER_LINEAR)
        return up[y0 - hy0 * s:y1 - hy0 * s, x0 - hx0 * s:x1 - hx0 * s]

    def nearest(self, model: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
        """An array at the model's scale (labels, masks) taken to the frame's pixels [y0:y1, x0:x1]."""
        s = self.s
        if s == 1:
            return model[y0:y1, x0:x1]
        part = model[y0 // s:-(-y1 // s), x0 // s:-(-x1 // s)]
        up = np.repeat(np.repeat(part, s, axis=0), s, axis=1)
        return up[y0 - (y0 // s) * s:y1 - (y0 // s) * s, x0 - (x0 // s) * s:x1 - (x0 // s) * s]

    def cut_roi(self, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
        return self.nearest(self.cut, x0, y0, x1, y1)

    def diff_roi(self, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
        """frame - model over the frame's pixels [y0:y1, x0:x1] [grey levels]."""
        if self.s == 1:
            return self.diff[y0:y1, x0:x1]
        self.pixels += (y1 - y0) * (x1 - x0)
        return self.gray[y0:y1, x0:x1].astype(np.float32) - self._model_roi(self.mean, x0, y0, x1, y1)

    def refine(self, labels: np.ndarray, i: int, stat: list[int]) -> tuple[np.ndarray, int, int, np.ndarray]:
        """Blob i of the model's scale as the frame's pixels: (window, x, y, contrast), the window's box at (x, y)
        and the frame's difference to the model over it. At full resolution: the pixels within one model pixel of
        the blob that differ from the model interpolated there on the blob's side by the threshold of the model
        pixel they are in; the blob's own pixels taken to the frame's if none does."""
        bx, by, bw, bh = stat[:4]
        if self.s == 1:
            return labels[by:by + bh, bx:bx + bw] == i, bx, by, self.diff[by:by + bh, bx:bx + bw]
        s = self.s
        own = labels[by:by + bh, bx:bx + bw] == i
        darker = float(np.sum(self.diff[by:by + bh, bx:bx + bw][own])) < 0.0
        x0, y0 = max(bx - 1, 0) * s, max(by - 1, 0) * s
        x1, y1 = min(bx + bw + 1, self.mean.shape[1]) * s, min(by + bh + 1, self.mean.shape[0]) * s
        small = labels[y0 // s:y1 // s, x0 // s:x1 // s] == i
        blob = np.repeat(np.repeat(small, s, axis=0), s, axis=1)
        near = np.repeat(np.repeat(cv2.dilate(small.view(np.uint8), _square(3)).view(bool), s, axis=0), s, axis=1)
        diff = self.gray[y0:y1, x0:x1].astype(np.float32) - self._model_roi(self.mean, x0, y0, x1, y1)
        self.pixels += diff.size
        thr2 = np.repeat(np.repeat(self.thr2[y0 // s:y1 // s, x0 // s:x1 // s], s, axis=0), s, axis=1)
        window = near & ((diff < 0) if darker else (diff > 0)) & (diff * diff > thr2)
        if not window.any():
            window = blob
        rows, cols = np.flatnonzero(window.any(axis=1)), np.flatnonzero(window.any(axis=0))
        r0, r1, c0, c1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
        return window[r0:r1, c0:c1], x0 + c0, y0 + r0, diff[r0:r1, c0:c1]
