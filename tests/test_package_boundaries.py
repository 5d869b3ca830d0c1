"""Each package declares what it imports, no node package imports another's internals, and no camera or sim
node loads the solver stack."""

import ast
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
PYTHON_PACKAGES = sorted(p.parent.name for p in SRC.glob("*/setup.py"))
SHARED_PACKAGES = {"segame_common", "segame_msgs"}  # what every node package may import
TEST_PACKAGES = {"segame_testing"}  # the tests' and benches' helpers: may import anything, no node imports them
NODE_PACKAGES = [p for p in PYTHON_PACKAGES if p not in SHARED_PACKAGES | TEST_PACKAGES]
# (importer, imported module) pairs allowed to cross a package boundary: the trial predicts P_d and fits the
# detection model with the planner's own model and site loader (one model, written once), reads the solution
# and builds its flights' plan messages with the planner's own reader and builders, never its nodes; it starts
# its flights' processes through the one supervisor (segame_bringup's library, no ROS)
CROSSINGS = {("segame_trial", "segame_planner.model"), ("segame_trial", "segame_planner.site"),
             ("segame_trial", "segame_planner.cli"), ("segame_trial", "segame_planner.solution_io"),
             ("segame_trial", "segame_planner.bilevel"), ("segame_trial", "segame_planner.conversions"),
             ("segame_trial", "segame_bringup.supervisor"), ("segame_trial", "segame_bringup.description"),
             # the trial's report shows the trial's own scoring, rows and record file (never a second copy),
             # of a site read by the planner's loader
             ("segame_viewer", "segame_trial.bag"), ("segame_viewer", "segame_trial.flights"),
             ("segame_viewer", "segame_trial.run"), ("segame_viewer", "segame_trial.scoring"),
             ("segame_viewer", "segame_trial.trial"), ("segame_viewer", "segame_trial.trial_cli"),
             ("segame_viewer", "segame_planner.cli"), ("segame_viewer", "segame_planner.site")}
# rosdep keys of the Python modules the packages import that are not ROS packages themselves
ROSDEP_KEYS = {"numpy": "python3-numpy", "yaml": "python3-yaml", "scipy": "python3-scipy", "httpx": "python3-httpx",
               "matplotlib": "python3-matplotlib", "tqdm": "python3-tqdm", "casadi": "python3-casadi-pip",
               "distributed": "python3-distributed-pip", "cv2": "python3-opencv", "pydantic": "python3-pydantic",
               "defusedxml": "python3-defusedxml", "httpcore": "python3-httpcore",
               "av": "python3-av", "numba": "python3-numba",
               "pymavlink": "python3-pymavlink", "cflib": "python3-cflib-pip",
               "foxglove": "python3-foxglove-sdk-pip", "mcap": "python3-mcap-pip",
               "mcap_ros2": "python3-mcap-ros2-support-pip", "pyproj": "python3-pyproj",
               "sklearn": "python3-sklearn"}
SOLVER_STACK = ("casadi", "scipy", "matplotlib", "segame_planner", "distributed")
NODE_MODULES = ["segame_ptz.ptz_driver_node", "segame_ptz.calibration_cli", "segame_detector.detector_node",
                "segame_sim.fakes.reolink", "segame_sim.fakes.onvif", "segame_sim.interface_echo_node",
                "segame_sim.sim_node",
                "segame_common.node_main", "segame_tracker.tracker_node", "segame_viewer.viewer_node",
                "segame_viewer.recorder_node"]
# what `segame --help` must not load: the detector's pipeline and OpenCV (`segame montecarlo`'s parser takes its
# defaults from the study's config, so the planner's solver loads with it)
CLI_HEAVY = ("cv2", "segame_detector.detector", "segame_detector.video_source")
# segame_sim's layers, lowest first: each may import only the layers below it, and none but the nodes ROS
SIM_LAYERS = ["segame_sim.world", "segame_sim.render", "segame_sim.fakes", "segame_sim.plan_cameras",
              "segame_sim.camera_process"]
ROS_MODULES = ("rclpy", "segame_msgs", "geometry_msgs", "nav_msgs", "sensor_msgs", "std_msgs", "diagnostic_msgs",
               "segame_common.node_main", "segame_common.qos", "segame_common.diagnostics")


def imported_modules(package: str) -> set[str]:
    """Every absolute module name the package's sources import."""
    names = set()
    for path in (SRC / package / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module)
    return names


def absolute_imports(path: Path, root: Path) -> set[str]:
    """Every module the file imports, relative imports resolved against its place under `root` (the
    package's source folder)."""
    here = [root.name, *path.relative_to(root).parent.parts]
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = here[:len(here) - node.level + 1] if node.level else []
            module = ".".join([*base, *([node.module] if node.module else [])])
            names.update([module] if node.module else [f"{module}.{a.name}" for a in node.names])
    return names


def layer_of(module: str) -> int | None:
    return next((i for i, layer in enumerate(SIM_LAYERS) if module == layer or module.startswith(layer + ".")), None)


def imported_top_modules(package: str) -> set[str]:
    return ({name.split(".")[0] for name in imported_modules(package)} - set(sys.stdlib_module_names)
            - {"__future__", package})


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


@pytest.mark.parametrize("package", NODE_PACKAGES)
def test_node_package_imports_no_other_node_package(package):
    crossing = {name for name in imported_modules(package)
                if name.split(".")[0] in {*NODE_PACKAGES, *TEST_PACKAGES} - {package}
                and (package, name) not in CROSSINGS}
    assert not crossing, f"{package} imports {sorted(crossing)}: move what both need to segame_common"


def test_cli_finds_registered_commands_without_loading_the_detector():
    """`segame --help` lists `detect` (segame_detector) and `montecarlo` through the entry-point group,
    without importing OpenCV or the detector's pipeline."""
    probe = ("import sys\n"
             "from segame_planner.cli import build_parser\n"
             "commands = build_parser()._subparsers._group_actions[0].choices\n"
             "print(' '.join(sorted(commands)))\n"
             f"print(','.join(m for m in {CLI_HEAVY!r} if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    commands, loaded = (proc.stdout.splitlines() + [""])[:2]
    assert set(commands.split()) >= {"solve", "evaluate", "montecarlo", "detect"}, commands
    assert not loaded, f"segame --help loads {loaded}"


def test_sim_layers_import_only_layers_below_and_no_ros():
    """world <- render <- fakes <- plan_cameras <- camera_process <- the nodes: a renderer that reached into a
    fake, or a core that imported ROS, would show here."""
    root = SRC / "segame_sim" / "segame_sim"
    wrong = []
    for path in sorted(root.rglob("*.py")):
        module = ".".join([root.name, *path.relative_to(root).with_suffix("").parts]).removesuffix(".__init__")
        own = layer_of(module)
        if own is None:
            continue
        for name in absolute_imports(path, root):
            other = layer_of(name)
            if (other is not None and other > own) or name.startswith(ROS_MODULES):
                wrong.append(f"{module} imports {name}")
    assert not wrong, wrong
    assert layer_of("segame_sim.render.frame") == 1 and layer_of("segame_sim.sim_node") is None
