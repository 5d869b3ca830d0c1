"""constraints.txt pins what the venv holds: each pin names an installed distribution at that version, and
each requirement is installed at a pinned version."""

from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]


def listed(name: str) -> list[str]:
    return [line.split("#")[0].strip() for line in (ROOT / name).read_text().splitlines()
            if line.split("#")[0].strip()]


def pins() -> dict[str, str]:
    pairs = (line.split("==") for line in listed("constraints.txt"))
    return {canonicalize_name(name): pinned for name, pinned in pairs}


def test_every_pin_is_installed_at_its_version():
    wrong = {}
    for name, pinned in pins().items():
        try:
            installed = version(name)
        except PackageNotFoundError:
            installed = None
        if installed != pinned:
            wrong[name] = (pinned, installed)
    assert not wrong, f"pinned (version, installed version): {wrong}"


def test_every_requirement_is_pinned():
    unpinned = [line for line in listed("requirements.txt") if canonicalize_name(Requirement(line).name) not in pins()]
    assert not unpinned, f"requirements.txt names {unpinned} without a pin in constraints.txt"
