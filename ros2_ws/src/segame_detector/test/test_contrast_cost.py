"""The local-contrast test and a proposal's figures, against brute force: what they read and what they give."""

import cv2
import numpy as np
from segame_detector.background import BackgroundConfig, PanningBackground, _local_contrast, _proposal
from segame_detector.ego_motion import Warp

IDENTITY = Warp(homography=np.eye(3))


def textured(seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(rng.normal(120, 30, (240, 320)).clip(0, 255).astype(np.uint8), (5, 5), 0)


def test_the_local_contrast_of_a_small_blob_is_the_whole_frames_hat_there():
    # brute force: the black-/top-hat of the whole frame with the blob's element, its median over the blob's pixels;
    # the test reads only the frame around the blob, and must give the same number wherever the blob is (borders too)
    gray = textured()
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(60):
        w, h = (int(v) for v in rng.integers(1, 16, 2))
        x, y = int(rng.integers(0, 320 - w)), int(rng.integers(0, 240 - h))
        window = rng.random((h, w)) < 0.6
        window[h // 2, w // 2] = True
        for darker in (True, False):
            diff = np.full((h, w), -20.0 if darker else 20.0, np.float32)
            p = _proposal(window, x, y, int(window.sum()), diff, gray[y:y + h, x:x + w])
            side = (max(w, h) + 4) | 1  # one element at full resolution for blobs under 20 px
            hat = cv2.morphologyEx(gray, cv2.MORPH_BLACKHAT if darker else cv2.MORPH_TOPHAT,
                                   cv2.getStructuringElement(cv2.MORPH_RECT, (side, side)))
            assert _local_contrast(gray, p, window) == float(np.median(hat[y:y + h, x:x + w][window])), (x, y, w, h)
            checked += 1
    assert checked == 120


def test_a_small_blobs_test_reads_the_frame_within_its_elements_reach_only():
    # a 3x3 dot's element is 7 px: its closing reads 6 px around it, so its test reads 15 x 15 px of the frame,
    # not the 31 x 31 px of a margin of twice the element
    sky = np.full((240, 320), 180, np.uint8)
    dot = sky.copy()
    dot[100:103, 150:153] = 80
    model = PanningBackground(BackgroundConfig(max_area=2000))
    for _ in range(10):
        model.apply(sky, IDENTITY)
    found = model.apply(dot, IDENTITY)
    assert len(found) == 1 and model.work.examined == 1, model.work
    assert model.work.test_pixels == 15 * 15, model.work


def test_a_proposals_centroid_peak_and_mass_are_the_weighted_sums_of_its_pixels():
    # brute force over the pixels of windows of every width and height from 1 to 6, two wide among them (OpenCV
    # would read a one-channel array of two columns as points), on an even background: there a pixel's share of the
    # target is its difference over the most extreme one's, so the centroid is the difference-weighted one
    rng = np.random.default_rng(5)
    for w in range(1, 7):
        for h in range(1, 7):
            window = rng.random((h, w)) < 0.7
            window[0, 0] = True
            sign = rng.choice([-1.0, 1.0])
            contrast = (sign * np.abs(rng.normal(0.0, 30.0, (h, w)))).astype(np.float32)
            frame = np.rint(128.0 + contrast).astype(np.uint8)
            contrast = frame.astype(np.float32) - 128.0  # the model an even 128
            p = _proposal(window, 40, 70, int(window.sum()), contrast, frame)
            weight = np.abs(contrast.astype(np.float64)) * window
            ys, xs = np.mgrid[70:70 + h, 40:40 + w]
            assert abs(p.mass - weight.sum()) <= 1e-4 * weight.sum(), (w, h)
            if weight.sum() > 0:
                assert abs(p.u - (weight * xs).sum() / weight.sum()) < 1e-4, (w, h)
                assert abs(p.v - (weight * ys).sum() / weight.sum()) < 1e-4, (w, h)
            assert abs(p.contrast - weight.max()) < 1e-4 and p.darker == ((contrast * window).sum() < 0), (w, h)


def test_a_target_across_an_edge_of_the_model_is_weighed_by_its_silhouette():
    # a 4 x 6 px target of tone 20 on the edge between a bright (220) and a dark (80) background, its top 3 rows on
    # the bright side: its pixels differ by 200 above and 60 below, yet it covers them all, so its centroid is its
    # middle, row 2.5 of the window (weighed by the difference it would be at row 1.69)
    model = np.vstack([np.full((3, 6), 220.0), np.full((3, 6), 80.0)]).astype(np.float32)
    frame = np.full((6, 6), 20, np.uint8)
    p = _proposal(np.ones((6, 6), bool), 10, 30, 36, frame - model, frame)
    assert abs(p.v - 32.5) < 1e-4 and abs(p.u - 12.5) < 1e-4, p
    assert abs(p.mass - 18 * 200 - 18 * 60) < 1e-3 and p.contrast == 200.0 and p.darker, p


def test_the_tests_of_many_blobs_run_together_give_each_blobs_own_hat_and_proposal():
    # a frame's tests run together: blobs of one element and side filtered side by side in one strip. Each blob's
    # local contrast must be the whole frame's hat over its pixels (brute force), however its neighbours in the strip
    # look (blobs of every size up to the large ones judged shrunk, on both sides, along the borders), and each
    # blob's proposal what it is alone
    from segame_detector.background import _contrast_boxes, _local_contrasts, _proposals

    gray = textured(8)
    rng = np.random.default_rng(9)
    boxes, pixels, darker = [], [], []
    for _ in range(150):
        w, h = (int(v) for v in rng.integers(1, 30, 2))
        x = int(rng.choice([0, 320 - w, rng.integers(0, 320 - w)]))
        y = int(rng.choice([0, 240 - h, rng.integers(0, 240 - h)]))
        window = rng.random((h, w)) < 0.6
        window[h // 2, w // 2] = True
        boxes.append((x, y, w, h))
        pixels.append(window.nonzero())
        darker.append(bool(rng.random() < 0.5))
    box = np.array(boxes)
    blob = np.repeat(np.arange(len(boxes)), [len(r) for r, _ in pixels])
    rows = np.concatenate([r for r, _ in pixels]) + box[blob, 1]
    cols = np.concatenate([q for _, q in pixels]) + box[blob, 0]
    together = _local_contrasts(gray, box, np.array(darker), blob, rows, cols)
    scale = _contrast_boxes(box, gray.shape)[4]
    assert (scale == 1).sum() > 50 and (scale > 1).sum() > 10, scale
    for k, (x, y, w, h) in enumerate(boxes):
        mine = blob == k
        window = np.zeros((h, w), bool)
        window[rows[mine] - y, cols[mine] - x] = True
        diff = np.full((h, w), -20.0 if darker[k] else 20.0, np.float32)
        alone = _proposal(window, x, y, int(window.sum()), diff, gray[y:y + h, x:x + w])
        assert _local_contrast(gray, alone, window) == together[k], k
        if scale[k] == 1:
            side = (max(w, h) + 4) | 1
            hat = cv2.morphologyEx(gray, cv2.MORPH_BLACKHAT if darker[k] else cv2.MORPH_TOPHAT,
                                   cv2.getStructuringElement(cv2.MORPH_RECT, (side, side)))
            assert together[k] == float(np.median(hat[y:y + h, x:x + w][window])), k
    contrast = np.where(np.array(darker)[blob], -1.0, 1.0).astype(np.float32) * rng.uniform(5, 60, len(blob))
    found = _proposals(box, blob, rows, cols, contrast.astype(np.float32), gray[rows, cols])
    for k, (x, y, w, h) in enumerate(boxes):
        mine = blob == k
        window, diff = np.zeros((h, w), bool), np.zeros((h, w), np.float32)
        window[rows[mine] - y, cols[mine] - x] = True
        diff[rows[mine] - y, cols[mine] - x] = contrast[mine]
        alone = _proposal(window, x, y, int(window.sum()), diff, gray[y:y + h, x:x + w])
        assert alone == found[k], k
