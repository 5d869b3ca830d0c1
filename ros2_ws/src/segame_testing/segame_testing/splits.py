"""The benches' one rule about the data splits: the held-out split is never looked at while tuning."""

from __future__ import annotations


def held_out_refusal(program: str, split: str, held_out_ok: bool) -> str | None:
    """The line a bench prints (then exits 2) when asked for the held-out split without the lead's decision."""
    if split == "held_out" and not held_out_ok:
        return (f"{program}: the held-out split is never looked at while tuning; the lead runs it with "
                "--held-out-ok and writes the run down in docs/data-splits.md")
    return None
