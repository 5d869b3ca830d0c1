"""`segame_scenegen`: write clips (video.mp4, pan.csv, intrinsics.yaml, truth.csv, meta.json) of a split."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2

from .clip import write_clip
from .params import MOTIONS, draw_clip
from .splits import KINDS, SCENEGEN, SPLITS


def clip_dir(root: Path, kind: str, seed: int, duration: float | None = None, motion: str = "line") -> Path:
    """<kind>_<seed>, with _<motion> when the drone does not fly straight and _<duration>s when the duration is not
    the kind's default."""
    return root / (f"{kind}_{seed:06d}" + (f"_{motion}" if motion != "line" else "")
                   + (f"_{duration:g}s" if duration is not None else ""))


def generate(root: Path, split: str, kind: str, count: int, offset: int = 0, duration: float | None = None,
             quiet: bool = False, motion: str = "line") -> list[Path]:
    """Clips `offset`..`offset + count - 1` of a split's range; a clip already complete in root is kept."""
    out = []
    for seed in SCENEGEN[split][kind].seeds(count, offset):
        d = clip_dir(root, kind, seed, duration, motion)
        if not (d / "meta.json").exists():
            write_clip(draw_clip(seed, kind, duration=duration, motion=motion), d)
            if not quiet:
                print(f"segame_scenegen: wrote {d}", flush=True)
        out.append(d)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="segame_scenegen", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("generate", help="clips of a split (docs/scenegen.md, docs/data-splits.md)")
    g.add_argument("--split", choices=SPLITS, required=True)
    g.add_argument("--kind", choices=KINDS, required=True)
    g.add_argument("--count", type=int, default=1)
    g.add_argument("--offset", type=int, default=0, help="first clip within the split's seed range")
    g.add_argument("--duration", type=float, default=None, help="[s] default 20 (encounter), 60 (clutter)")
    g.add_argument("--out", required=True, help="folder; each clip goes into <kind>_<seed>/")
    g.add_argument("--motion", choices=MOTIONS, default="line", help="the drone's flight (params.MOTIONS)")
    o = sub.add_parser("one", help="one clip of any seed")
    o.add_argument("--seed", type=int, required=True)
    o.add_argument("--kind", choices=KINDS, required=True)
    o.add_argument("--duration", type=float, default=None)
    o.add_argument("--out", required=True)
    o.add_argument("--motion", choices=MOTIONS, default="line")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    try:
        if args.cmd == "generate":
            generate(Path(args.out), args.split, args.kind, args.count, args.offset, args.duration,
                     motion=args.motion)
        else:
            write_clip(draw_clip(args.seed, args.kind, duration=args.duration, motion=args.motion), Path(args.out))
    except (ValueError, OSError) as e:
        print(f"segame_scenegen: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
