"""The data splits: which scenes may be tuned on, which are for checking a choice, which are never looked at.

docs/data-splits.md explains the rules; this is the machine-readable manifest the benchmarks read.

- train: anything may be tuned on it (thresholds, cues, classifier fits).
- validation: for checking a choice made on train; figures from it are reported, and a choice that was
  changed after seeing them makes those clips train from then on (move the range here).
- held_out: never looked at while tuning; only the lead runs it, and each run is written down in
  docs/data-splits.md.
"""

from __future__ import annotations

from dataclasses import dataclass

SPLITS = ("train", "validation", "held_out")
KINDS = ("encounter", "clutter")


@dataclass(frozen=True)
class SeedRange:
    first: int
    count: int

    def seeds(self, n: int | None = None, offset: int = 0) -> list[int]:
        n = self.count - offset if n is None else n
        if offset < 0 or n < 0 or offset + n > self.count:
            raise ValueError(f"seeds {offset}..{offset + n - 1} outside this range of {self.count}")
        return list(range(self.first + offset, self.first + offset + n))

    def __contains__(self, seed: int) -> bool:
        return self.first <= seed < self.first + self.count


# segame_scenegen: the seed is draw_clip's seed; encounter clips are 20 s, clutter clips 60 s.
SCENEGEN: dict[str, dict[str, SeedRange]] = {
    "train": {"encounter": SeedRange(0, 10_000), "clutter": SeedRange(100_000, 10_000)},
    "validation": {"encounter": SeedRange(10_000, 1_000), "clutter": SeedRange(110_000, 1_000)},
    "held_out": {"encounter": SeedRange(20_000, 1_000), "clutter": SeedRange(120_000, 1_000)},
}

# scripts/bench_detector.py (segame_sim's renderer): encounter pass i (--first-pass, seed 100 + i) and
# clutter clip j (--clutter-first, seed 1000 + j). Train holds every index the README, docs and history
# mention up to the time this manifest was written (passes 0-239, clutter 0-459, all tuned on or looked at);
# pass indices stop short of 900, whose seed would be clutter clip 0's.
BENCH_DETECTOR: dict[str, dict[str, SeedRange]] = {
    "train": {"encounter": SeedRange(0, 240), "clutter": SeedRange(0, 460)},
    "validation": {"encounter": SeedRange(240, 240), "clutter": SeedRange(460, 240)},
    "held_out": {"encounter": SeedRange(600, 240), "clutter": SeedRange(2000, 240)},
}

SOURCES = {"segame_scenegen": SCENEGEN, "bench_detector": BENCH_DETECTOR}


def split_of(source: str, kind: str, seed: int) -> str | None:
    """The split a seed (scenegen) or index (bench_detector) belongs to, None when it is in none."""
    for split, kinds in SOURCES[source].items():
        if seed in kinds[kind]:
            return split
    return None


# the random seed each source's index stands for (bench_detector: encounter_spec and clutter_spec)
SEED_OF = {
    "segame_scenegen": {"encounter": lambda i: i, "clutter": lambda i: i},
    "bench_detector": {"encounter": lambda i: 100 + i, "clutter": lambda i: 1000 + i},
}


def check_disjoint() -> None:
    """No two ranges of a source share a random seed (a seed in two splits would leak)."""
    for source, table in SOURCES.items():
        spans = sorted((SEED_OF[source][k](r.first), SEED_OF[source][k](r.first) + r.count, f"{s}/{k}")
                       for s, ks in table.items() for k, r in ks.items())
        for (_a0, a1, na), (b0, _b1, nb) in zip(spans, spans[1:], strict=False):
            if b0 < a1:
                raise ValueError(f"{source}: {na} and {nb} share seeds {b0}..{a1 - 1}")
