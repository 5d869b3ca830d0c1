"""A site's NLPs (CasADi functions with their derivatives) kept on disk, so a later process loads them instead of
building them again.

Building the attacker and defender NLPs of the case study (their graphs, CasADi's derivatives of them) is about
0.11 s of CPU of the CLI's 1 s; loading the same functions serialized takes about a third of that. An entry's key
is a digest of everything the functions are built from: the NLP's kind and arguments (the site among them,
pickled), the source of this package's and segame_common's modules (the pan law of the headings is there) and
CasADi's version, so an entry is never read for anything else.
Only functions without Python callbacks can be kept (the occluded NLPs' closed-form terms are callbacks).

Where: $SEGAME_NLP_CACHE, or ~/.cache/segame/nlp; SEGAME_NLP_CACHE=off keeps nothing. The KEPT entries used last
stay (a Monte Carlo study's sites do not fill the disk). A missing, partial or unreadable entry is built again.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import casadi as ca

CACHE_VARIABLE = "SEGAME_NLP_CACHE"
KEPT = 12  # entries kept; an entry is one NLP's functions, 1-3 MB


def cache_directory() -> Path | None:
    """The cache's directory, or None when it is switched off."""
    chosen = os.environ.get(CACHE_VARIABLE, "")
    if chosen.lower() == "off":
        return None
    if chosen:
        return Path(chosen)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "segame" / "nlp"


@functools.cache
def _code_digest() -> bytes:
    """What the functions' construction depends on besides its arguments: the source of this package and of
    segame_common (the pan law the headings come from, among others), and CasADi's version."""
    import segame_common

    digest = hashlib.sha256(f"{ca.__version__} {sys.version_info[:2]}".encode())
    for package in (Path(__file__).parent, Path(segame_common.__file__).parent):
        for source in sorted(package.glob("*.py")):
            digest.update(f"{package.name}/{source.name}".encode())
            digest.update(source.read_bytes())
    return digest.digest()


def entry_key(kind: str, arguments: tuple) -> str:
    """The digest naming an entry of NLP `kind` built from `arguments` (picklable: the site, its tolerances)."""
    digest = hashlib.sha256(_code_digest())
    digest.update(kind.encode())
    digest.update(pickle.dumps(arguments, protocol=5))
    return f"{kind}-{digest.hexdigest()[:32]}"


def kept_functions(kind: str, arguments: tuple, build: Callable[[], dict[str, ca.Function]]) -> dict[str, ca.Function]:
    """`build()`'s functions, loaded from the cache when an earlier process kept them, else built and kept."""
    directory = cache_directory()
    if directory is None:
        return build()
    path = directory / f"{entry_key(kind, arguments)}.pickle"
    loaded = _load(path)
    if loaded is not None:
        return loaded
    functions = build()
    _store(path, functions)
    return functions


def _load(path: Path) -> dict[str, ca.Function] | None:
    try:
        serialized = pickle.loads(path.read_bytes())
        functions = {name: ca.Function.deserialize(text) for name, text in serialized.items()}
        os.utime(path)  # used last: kept longest
        return functions
    except Exception:  # noqa: BLE001 - whatever a damaged or foreign entry raises, it is built again
        return None


def _store(path: Path, functions: dict[str, ca.Function]) -> None:
    """Written to a temporary file and renamed, so a concurrent reader sees the whole entry or none; a cache
    that cannot be written is no cache (the solve goes on)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        data = pickle.dumps({name: f.serialize() for name, f in functions.items()}, protocol=5)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=".partial-", delete=False) as out:
            out.write(data)
        os.replace(out.name, path)
        entries = sorted(path.parent.glob("*.pickle"), key=lambda p: p.stat().st_mtime, reverse=True)
        for stale in entries[KEPT:]:
            stale.unlink(missing_ok=True)
    except OSError:
        return
