"""The benches' one rule about the data splits: the held-out split is never looked at while tuning."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable


def held_out_refusal(program: str, split: str, held_out_ok: bool) -> str | None:
    """The line a bench prints (then exits 2) when asked for the held-out split without the lead's decision."""
    if split == "held_out" and not held_out_ok:
        return (f"{program}: the held-out split is never looked at while tuning; the lead runs it with "
                "--held-out-ok and writes the run down in docs/data-splits.md")
    return None


def refused(program: str, splits: Iterable[str], held_out_ok: bool) -> bool:
    """Whether the bench must stop (exit 2): the refusal printed for the first held-out split of `splits`."""
    for split in splits:
        refusal = held_out_refusal(program, split or "", held_out_ok)
        if refusal:
            print(refusal, file=sys.stderr)
            return True
    return False


def one_core(cpu: int) -> None:
    """A bench's CPU figures are one core's: the process pinned to `cpu` (-1: not pinned), OpenCV single-threaded."""
    if cpu >= 0:
        os.sched_setaffinity(0, {cpu})
    import cv2

    cv2.setNumThreads(1)
