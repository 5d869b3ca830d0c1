"""Each package declares what it imports, and no camera or sim node loads the solver stack."""

import ast
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
PYTHON_PACKAGES = ["segame_common", "segame_planner", "segame_ptz", "segame_sim", "segame_tracker"]
# rosdep keys of the Python modules the packages import that are not ROS packages themselves
ROSDEP_KEYS = {"numpy": "python3-numpy", "yaml": "python3-yaml", "scipy": "python3-scipy", "httpx": "python3-httpx",
               "matplotlib": "python3-matplotlib", "tqdm": "python3-tqdm", "casadi": "python3-casadi-pip",
               "distributed": "python3-distributed-pip", "cv2": "python3-opencv", "pydantic": "python3-pydantic",
               "defusedxml": "python3-defusedxml", "httpcore": "python3-httpcore",
               "av": "python3-av", "numba": "python3-numba"}
SOLVER_STACK = ("casadi", "scipy", "matplotlib", "segame_planner", "distributed")
NODE_MODULES = ["segame_ptz.ptz_driver_node", "segame_ptz.calibration_cli", "segame_sim.fake_reolink",
                "segame_sim.fake_onvif", "segame_sim.interface_echo_node", "segame_common.node_main",
                "segame_tracker.tracker_node"]


def imported_top_modules(package: str) -> set[str]:
    names = set()
    for path in (SRC / package / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {"__future__", package}


def declared_dependencies(package: str) -> set[str]:
    root = ET.parse(SRC / package / "package.xml").getroot()
    return {e.text.strip() for tag in ("depend", "exec_depend") for e in root.iter(tag)}


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_package_xml_declares_every_import(package):
    wanted = {ROSDEP_KEYS.get(name, name) for name in imported_top_modules(package)}
    missing = wanted - declared_dependencies(package)
    assert not missing, f"{package}/package.xml lacks <exec_depend> for {sorted(missing)}"


@pytest.mark.parametrize("module", NODE_MODULES)
def test_node_module_does_not_load_the_solver(module):
    probe = (f"import sys, {module}; "
             f"print(','.join(m for m in {SOLVER_STACK!r} if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1:] in ([], [""]), f"{module} loads {proc.stdout.strip()}"
