"""The proposal stage on drawn frames: a small target alone, and one inside a larger change (a crown that swayed)."""

from dataclasses import replace

import cv2
import numpy as np
from segame_detector.background import BackgroundConfig, FaintConfig, PanningBackground
from segame_detector.ego_motion import Warp

SKY, CROWN, DRONE = 180, 60, 100  # [grey levels]
IDENTITY = Warp(homography=np.eye(3))
CONFIG = BackgroundConfig(max_area=2000)  # [px] the detector lowers it to the target's image at its nearest


def scene(crown_x: int, drone: tuple[int, int] | None = None) -> np.ndarray:
    """A 640x360 frame: sky, a dark crown (a disc of 90 px radius centred at crown_x) and a 7x4 px drone."""
    frame = np.full((360, 640), SKY, np.uint8)
    cv2.circle(frame, (crown_x, 180), 90, CROWN, -1)
    if drone is not None:
        u, v = drone
        frame[v - 2:v + 2, u - 3:u + 4] = DRONE
    return frame


def proposals_after_learning(last: np.ndarray, config: BackgroundConfig = CONFIG,
                             gates: np.ndarray | None = None) -> list:
    """Learn the still scene with the crown at 300 px, then judge `last`."""
    model = PanningBackground(config)
    for _ in range(30):
        model.apply(scene(300), IDENTITY)
    return model.apply(last, IDENTITY, gates)


def near(proposals: list, u: float, v: float) -> list:
    return [p for p in proposals if abs(p.u - u) <= 3 and abs(p.v - v) <= 3]


def test_a_small_target_on_the_sky_is_a_proposal_of_its_own():
    found = near(proposals_after_learning(scene(300, drone=(520, 100))), 520, 100)
    assert len(found) == 1 and not found[0].within_change


def test_a_target_inside_the_change_a_swaying_crown_makes_is_found_there_when_a_track_takes_it():
    # the crown swayed 40 px left: its right side shows sky where the model has the crown, a 40 px crescent of
    # change that holds the drone. The change is searched only where it reaches the gate of a track with the hits to
    # take a proposal found inside a change (4th column): elsewhere what it holds is never used
    last = scene(260, drone=(370, 180))
    taking, young = np.array([[372.0, 182.0, 15.0, 1.0]]), np.array([[372.0, 182.0, 15.0, 0.0]])
    found = near(proposals_after_learning(last, gates=taking), 370, 180)
    assert len(found) == 1 and found[0].within_change
    assert 5 <= found[0].width <= 9 and 2 <= found[0].height <= 6
    assert not near(proposals_after_learning(last, replace(CONFIG, change_search_budget=0), taking), 370, 180)
    assert not near(proposals_after_learning(last, gates=young), 370, 180)
    assert not near(proposals_after_learning(last), 370, 180)


def test_a_blurred_targets_contrast_mass_follows_its_silhouette_more_than_its_foreground_does():
    # the 7x4 px drone blurred (the optics, the codec) at two contrasts: the threshold cuts the fainter one's
    # profile narrower, so its foreground shrinks; its contrast mass over its peak (the area it would fill at its
    # peak contrast everywhere) shrinks half as much in ln
    blobs = []
    for darker in (100, 60):
        frame = np.full((360, 640), SKY, np.float32)
        frame[98:102, 517:524] = SKY - darker
        blurred = np.clip(cv2.GaussianBlur(frame, (0, 0), 1.0), 0, 255).astype(np.uint8)
        (blob,) = near(proposals_after_learning(blurred), 520, 100)
        blobs.append(blob)
    strong, faint = blobs
    foreground_change = np.log(strong.area / faint.area)
    silhouette_change = np.log((strong.mass / strong.contrast) / (faint.mass / faint.contrast))
    assert foreground_change > 0.3
    assert 0.0 <= silhouette_change < 0.6 * foreground_change


def test_the_change_alone_proposes_nothing():
    assert proposals_after_learning(scene(260)) == []


def test_a_frame_over_its_budget_examines_the_tracks_gates_first():
    # 200 dark dots appear at once, each more contrasting than the target; the budget examines 20 blobs. Ranked by
    # contrast alone the target is dropped; inside an existing track's gate it is examined first, and counted so
    config = replace(CONFIG, max_examined=20)
    last = scene(300, drone=(520, 100))
    rng = np.random.default_rng(3)
    for u, v in zip(rng.integers(20, 620, 200), rng.integers(250, 350, 200), strict=True):
        last[v:v + 3, u:u + 3] = 20
    model = PanningBackground(config)
    for _ in range(30):
        model.apply(scene(300), IDENTITY)
    ungated = model.apply(last, IDENTITY)
    assert not near(ungated, 520, 100) and model.work.blobs_dropped > 150, model.work
    model = PanningBackground(config)
    for _ in range(30):
        model.apply(scene(300), IDENTITY)
    gated = model.apply(last, IDENTITY, gates=np.array([[522.0, 98.0, 10.0]]))
    assert len(near(gated, 520, 100)) == 1 and model.work.gated == 1 and model.work.examined == 20, model.work


def textured(shift: int, drone: tuple[int, int] | None = None) -> np.ndarray:
    """A 320x180 frame of smooth texture (blurred noise, gradients up to about 20 grey levels a pixel) moved `shift`
    px right, and a 6x3 px dark drone."""
    rng = np.random.default_rng(5)
    texture = cv2.GaussianBlur(rng.normal(0.0, 1.0, (180, 340)).astype(np.float32), (0, 0), 1.5)
    texture = 128.0 + texture * (50.0 / texture.std())
    frame = texture[:, 10 - shift:330 - shift].copy()
    if drone is not None:
        u, v = drone
        frame[v - 1:v + 2, u - 3:u + 3] = 40.0
    return np.clip(frame, 0, 255).astype(np.uint8)


def test_texture_the_warp_misplaces_by_a_pixel_proposes_nothing_but_the_drone():
    # the model learns the texture in place; the last frame has it 1 px off (a pan reading off by a count, the
    # mount's shake): every edge differs from the model's own pixel, none from the range of its neighbours (the
    # frame's first column is new texture, which no warp here says)
    for tolerance, floods in ((1, False), (0, True)):
        model = PanningBackground(replace(CONFIG, tolerance=tolerance))
        for _ in range(30):
            model.apply(textured(0), IDENTITY)
        found = [p for p in model.apply(textured(1, drone=(200, 90)), IDENTITY) if p.x > 0]
        assert (len(found) > 5) == floods, (tolerance, len(found))
        assert len(near(found, 200, 90)) == (0 if floods else 1)  # in the flood the budget drops the drone



def noisy_sky(rng: np.random.Generator, drone: tuple[int, int] | None = None, darker: float = 0.0) -> np.ndarray:
    """A 320x180 frame of sky at 150 grey levels with fresh noise of 4 grey levels per pixel, and a 6x6 px drone
    `darker` than the sky: 10 grey levels is under the per-pixel test's floor (12) and its 4 sigma (16)."""
    frame = 150.0 + rng.normal(0.0, 4.0, (180, 320))
    if drone is not None:
        u, v = drone
        frame[v - 3:v + 3, u - 3:u + 3] -= darker
    return np.clip(frame, 0, 255).astype(np.uint8)


def test_a_target_near_the_pixel_noise_is_found_by_the_faint_channel_alone():
    # the per-pixel test cannot separate a 10-level target from 4-level noise; the residual averaged over the
    # target's size (the faint channel) can, and the noise alone proposes almost nothing there
    for levels in ((), (1, 2)):
        rng = np.random.default_rng(8)
        model = PanningBackground(replace(CONFIG, faint=FaintConfig(levels=levels)))
        for _ in range(40):
            model.apply(noisy_sky(rng), IDENTITY)
        found, others = 0, 0
        for _ in range(5):
            proposals = model.apply(noisy_sky(rng, (160, 90), darker=10.0), IDENTITY)
            found += len(near(proposals, 160, 90)) == 1
            others += len(proposals) - len(near(proposals, 160, 90))
        assert found == (5 if levels else 0), (levels, found)
        assert others <= 2, (levels, others)


PAN_STEP = 5  # [px] the view moves left by this much a frame: the pan reveals a 5 px strip on the right


def panned_sky(frame: int, drone: float | None = None) -> np.ndarray:
    """A 320x180 view of a sky over a darker band, panned `frame` * PAN_STEP px, and a 7x4 px dark drone centred at
    column `drone`, row 50 of this view (cut by the frame's border where it reaches over it)."""
    world = np.full((180, 320 + 20 * PAN_STEP), SKY, np.uint8)
    world[120:, :] = 120
    view = world[:, frame * PAN_STEP:frame * PAN_STEP + 320].copy()
    if drone is not None:
        u = int(round(drone))
        view[48:52, max(u - 3, 0):u + 4] = DRONE
    return view


def test_a_target_cut_by_the_strip_the_pan_has_not_judged_yet_or_by_the_border_is_not_proposed():
    # with a 4 frame warm-up the last 4 strips the pan revealed (columns 300-319) are not judged yet: a drone across
    # column 299/300 is foreground only on its judged side, and its centroid would lie 1.5 px towards it. A drone
    # across the frame's left border is cut the same way. Whole, the same drone is proposed at its centre
    pan = Warp(homography=np.array([[1.0, 0.0, -PAN_STEP], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    for u, whole in ((200.0, True), (299.0, False), (1.0, False), (313.0, False)):
        model = PanningBackground(CONFIG)
        model.apply(panned_sky(0), None)
        for k in range(1, 8):
            model.apply(panned_sky(k), pan)
        proposals = model.apply(panned_sky(8, drone=u), pan)
        found = [p for p in proposals if abs(p.v - 49.5) <= 3 and abs(p.u - u) <= 6]
        assert len(proposals) == len(found), proposals  # the band and the sky propose nothing
        if whole:
            assert len(found) == 1 and abs(found[0].u - u) < 0.3 and model.work.blobs_cut == 0, found
        else:  # the drone at 313 is all in the strip not judged: no blob at all
            assert found == [] and model.work.blobs_cut == (0 if u > 300 else 1), (u, found, model.work)


def test_a_box_the_pan_has_not_judged_yet_or_past_the_border_is_unproposable():
    # the same frames: the strip the pan revealed in the last 4 frames (columns 300-319) is not judged yet, and a box
    # across column 300, inside the strip or across the frame's left border could hold no proposal; the tracks
    # that expect their target there take nothing (detector.Detector._unseen)
    pan = Warp(homography=np.array([[1.0, 0.0, -PAN_STEP], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    model = PanningBackground(CONFIG)
    boxes = np.array([[u, 49.5, 8.0, 8.0] for u in (200.0, 290.0, 299.0, 313.0, 1.0, 330.0)])
    assert not model.unproposable(boxes).any()  # before a frame
    model.apply(panned_sky(0), None)
    for k in range(1, 9):
        model.apply(panned_sky(k), pan)
    assert model.unproposable(boxes).tolist() == [False, False, True, True, True, True]


def squares(count: int) -> np.ndarray:
    """The learnt scene with `count` dark 30x30 px squares on the sky, away from the crown."""
    frame = scene(300)
    spots = [(x, y) for x in (410, 470, 530, 590, 20, 80, 140) for y in (20, 120, 220, 300)][:count]
    for x, y in spots:
        frame[y:y + 30, x:x + 30] = DRONE
    return frame


def test_a_frame_of_large_blobs_reads_no_more_of_it_than_its_tests_pixels():
    # each square's local-contrast test reads about 166x166 px of the frame around it (twice its element on each
    # side): the tests stop at the frame's budget of pixels, whatever the number of blobs, and what they leave is
    # counted as dropped; without the cap every square is examined
    capped = replace(CONFIG, max_test_pixels=200_000)
    for count in (12, 28):
        model = PanningBackground(capped)
        for _ in range(30):
            model.apply(scene(300), IDENTITY)
        model.apply(squares(count), IDENTITY)
        w = model.work
        assert w.blobs == count and 0 < w.examined < count and w.test_pixels <= 200_000, w
        assert w.blobs_dropped == count - w.examined, w
    uncapped = PanningBackground(replace(CONFIG, max_test_pixels=10 ** 9))
    for _ in range(30):
        uncapped.apply(scene(300), IDENTITY)
    uncapped.apply(squares(28), IDENTITY)
    assert uncapped.work.examined == 28 and uncapped.work.test_pixels > 500_000, uncapped.work


def dotted(count: int, shift: int = 0) -> np.ndarray:
    """A 640x360 sky with `count` dark 3x3 px dots on a fixed grid of places, all moved `shift` px right."""
    frame = np.full((360, 640), SKY, np.uint8)
    rng = np.random.default_rng(21)
    for u, v in zip(rng.integers(8, 620, count), rng.integers(8, 340, count), strict=True):
        frame[v:v + 3, u + shift:u + shift + 3] = CROWN
    return frame


def test_a_frame_with_more_edges_than_its_budget_costs_the_budget_not_the_edges():
    # the scene learnt in place, the last frame 4 px off (a pan reading off by more than the tolerance): each dot's
    # two edges are foreground. With the model at half resolution the per-pixel steps work on its pixels, a quarter
    # of the frame's, whatever it shows; what is read at full resolution (the tests, the refinement around each
    # blob examined) stays within the tests' budget however many edges there are; the rest is counted as dropped
    capped = replace(CONFIG, max_examined=40, max_test_pixels=100_000, scale=2)
    works = {}
    for count in (100, 400, 1600):
        model, still = PanningBackground(capped), dotted(count)
        for _ in range(8):
            model.apply(still, IDENTITY)
        model.apply(dotted(count, shift=4), IDENTITY)
        works[count] = w = model.work
        assert w.model_pixels == 640 * 360 // 4, w
        assert w.examined <= 40 and w.test_pixels <= 100_000 and w.refined_pixels <= w.test_pixels, w
    assert works[1600].blobs > 4 * works[100].blobs and works[1600].examined == works[400].examined == 40, works
    assert works[1600].blobs_dropped > works[400].blobs_dropped > 0, works
    full_reads = {n: w.refined_pixels + w.test_pixels for n, w in works.items()}
    assert full_reads[1600] <= 1.5 * full_reads[400], full_reads


def test_the_blobs_stats_from_the_foregrounds_own_pixels_are_opencvs():
    from segame_detector.background import SPARSE_FOREGROUND, _label

    rng = np.random.default_rng(40)
    sparse = set()
    for share in (0.0, 0.002, 0.01, 0.3):  # none, sparse (summed over its own pixels), a flood (OpenCV's pass)
        mask = cv2.dilate((rng.uniform(size=(360, 640)) < share).astype(np.uint8), np.ones((2, 3), np.uint8))
        n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
        got_n, got_labels, got_stats, got_centroids, (rows, cols, lab) = _label(mask)
        assert got_n == n and np.array_equal(got_labels, labels), share
        assert np.array_equal(got_stats[1:], stats[1:]) and np.allclose(got_centroids[1:], centroids[1:]), share
        assert np.array_equal(lab, labels[rows, cols]) and len(rows) == np.count_nonzero(mask), share
        sparse.add(0 < np.count_nonzero(mask) <= SPARSE_FOREGROUND * mask.size)
    assert sparse == {True, False}  # both ways were taken


def test_a_held_target_is_not_learnt_and_leaves_no_ghost_where_it_was():
    # a target that stands still on the sky wears into the model within about 60 frames; held (the box where the
    # detector expects a target it reports: Detector.held) it is proposed for as long as it stands there. A box
    # elsewhere holds nothing of it, and when the target moves on the pixels it left are no proposal
    def first_frame_lost(held, frames: int = 100, moved_at: int | None = None) -> tuple[int | None, bool]:
        model = PanningBackground(CONFIG)
        for _ in range(30):
            model.apply(scene(300), IDENTITY)
        lost, ghost = None, False
        for n in range(frames):
            at = (520, 100) if moved_at is None or n < moved_at else (560, 100)
            proposals = model.apply(scene(300, drone=at), IDENTITY, held=held)
            if lost is None and not near(proposals, *at):
                lost = n
            ghost = ghost or (at != (520, 100) and bool(near(proposals, 520, 100)))
        return lost, ghost

    box = np.array([[515.0, 96.0, 526.0, 103.0]])  # (x0, y0, x1, y1) around the 7x4 px target at (520, 100)
    free, _ = first_frame_lost(None)
    assert free is not None and 30 <= free <= 80, free
    assert first_frame_lost(box) == (None, False)
    assert first_frame_lost(np.array([[400.0, 96.0, 411.0, 103.0]]))[0] == free
    lost, ghost = first_frame_lost(box, moved_at=free - 10)
    assert lost is None and not ghost
