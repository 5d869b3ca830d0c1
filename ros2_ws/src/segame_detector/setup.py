from glob import glob

from setuptools import find_packages, setup

package_name = "segame_detector"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", glob("config/*.yaml")),
    ],
    package_data={package_name: ["models/clutter_model.json", "models/clutter_model.md"]},
    install_requires=["setuptools"],
    tests_require=["pytest"],
    zip_safe=True,
    maintainer="segame developers",
    maintainer_email="segame@example.com",
    description="The OpenCV drone detector: a camera's video and pan state in, sightings out; `segame detect`.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "detector = segame_detector.detector_node:main",
        ],
        # subcommands of the `segame` CLI (segame_planner.cli loads this group; no import between the packages)
        "segame.commands": [
            "detect = segame_detector.detect_cli:add_detect_parser",
            "detect-train = segame_detector.train_cli:add_train_parser",
        ],
    },
)
