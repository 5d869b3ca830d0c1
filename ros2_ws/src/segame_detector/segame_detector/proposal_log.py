"""A clip's tracker input kept on disk: every frame's time, pan and proposals, the camera and the truth.

The proposal stage (ego-motion, background, blobs) is the costly part of the detector; the tracking stage
and the clutter classifier (clutter_model.py) are replayed on its output in seconds. One file per clip
(NumPy .npz, read with allow_pickle=False, so a file from elsewhere is data and never code):

- `frame_time` [s], `frame_yaw` [rad] (F,): each frame on the pan log's clock and the pan it was judged at;
- `proposals` (N, 11): frame index, then Proposal's u, v, x, y, width, height, area, contrast, mass,
  within_change;
- `camera` (12,): width, height, focal, cx, cy, tilt, then the 5 OpenCV distortion terms, then the fps;
- `truth` (T, 7): scoring.TRUTH_COLUMNS (time_s, bearing_rad, elevation_rad, u_px, v_px, span_px, in_view);
- `about`: a JSON string naming the clip's source, kind, seed and split (what a model card lists).
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .background import Proposal
from .intrinsics import CameraGeometry
from .scoring import Truth

MAX_LOG_BYTES = 512 * 1024 * 1024
PROPOSAL_COLUMNS = ("frame", "u", "v", "x", "y", "width", "height", "area", "contrast", "mass", "within_change")


@dataclass(frozen=True)
class ProposalLog:
    frame_time: np.ndarray  # [s] (F,)
    frame_yaw: np.ndarray  # [rad] (F,)
    proposals: list[list[Proposal]]  # per frame
    geometry: CameraGeometry
    fps: float
    truth: Truth
    about: dict  # source, kind, seed, split

    def frames(self):
        """(time, yaw, proposals) per frame."""
        return zip(self.frame_time.tolist(), self.frame_yaw.tolist(), self.proposals, strict=True)


def truth_from_rows(rows: np.ndarray) -> Truth:
    """scoring.Truth from (T, 7) rows in TRUTH_COLUMNS order."""
    return Truth(rows[:, 0], rows[:, 1], rows[:, 3], rows[:, 4], rows[:, 5], rows[:, 6] == 1.0)


def _truth_rows(truth: Truth) -> np.ndarray:
    nan = np.full(len(truth.time), np.nan)
    return np.column_stack([truth.time, truth.bearing, nan, truth.u, truth.v, truth.span,
                            truth.in_view.astype(float)])


def write_log(path: str | Path, frame_time, frame_yaw, proposals: list[list[Proposal]], geometry: CameraGeometry,
              fps: float, truth: Truth, about: dict) -> None:
    rows = [(k, p.u, p.v, p.x, p.y, p.width, p.height, p.area, p.contrast, p.mass, float(p.within_change))
            for k, frame in enumerate(proposals) for p in frame]
    camera = [geometry.width, geometry.height, geometry.focal, geometry.cx, geometry.cy, geometry.tilt,
              *geometry.distortion, fps]
    path = Path(path)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, frame_time=np.asarray(frame_time, float), frame_yaw=np.asarray(frame_yaw, float),
                        proposals=np.array(rows, float).reshape(-1, len(PROPOSAL_COLUMNS)),
                        camera=np.array(camera, float), truth=_truth_rows(truth), about=np.array(json.dumps(about)))
    tmp.replace(path)


def read_log(path: str | Path) -> ProposalLog:
    """The log; ValueError naming the file and the array otherwise."""
    path = Path(path)
    if not path.is_file() or path.stat().st_size > MAX_LOG_BYTES:
        raise ValueError(f"{path}: not a proposal log of at most {MAX_LOG_BYTES} bytes")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in ("frame_time", "frame_yaw", "proposals", "camera", "truth", "about")}
    except (KeyError, OSError, ValueError, zipfile.BadZipFile, io.UnsupportedOperation) as exc:
        raise ValueError(f"{path}: not a proposal log ({exc})") from None
    t, yaw, props, cam = arrays["frame_time"], arrays["frame_yaw"], arrays["proposals"], arrays["camera"]
    if t.ndim != 1 or yaw.shape != t.shape:
        raise ValueError(f"{path}: frame_time and frame_yaw must be one value per frame")
    if props.ndim != 2 or props.shape[1] != len(PROPOSAL_COLUMNS):
        raise ValueError(f"{path}: proposals must have columns {','.join(PROPOSAL_COLUMNS)}")
    if cam.shape != (12,) or arrays["truth"].ndim != 2 or arrays["truth"].shape[1] != 7:
        raise ValueError(f"{path}: camera must hold 12 numbers and truth 7 columns")
    frames: list[list[Proposal]] = [[] for _ in range(len(t))]
    for row in props:
        k = int(row[0])
        if not 0 <= k < len(t):
            raise ValueError(f"{path}: proposals: frame {k} is not one of the {len(t)} frames")
        frames[k].append(Proposal(float(row[1]), float(row[2]), int(row[3]), int(row[4]), int(row[5]), int(row[6]),
                                  int(row[7]), float(row[8]), float(row[9]), bool(row[10])))
    geometry = CameraGeometry(int(cam[0]), int(cam[1]), float(cam[2]), float(cam[3]), float(cam[4]), float(cam[5]),
                              tuple(float(x) for x in cam[6:11]))
    about = json.loads(str(arrays["about"]))
    return ProposalLog(t, yaw, frames, geometry, float(cam[11]), truth_from_rows(arrays["truth"]), about)
