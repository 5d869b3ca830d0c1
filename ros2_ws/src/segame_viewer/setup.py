from glob import glob

from setuptools import find_packages, setup

package_name = "segame_viewer"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", glob("config/*.yaml")),
        (f"share/{package_name}/layouts", glob("layouts/*.json")),
    ],
    install_requires=["setuptools"],
    tests_require=["pytest"],
    zip_safe=True,
    maintainer="segame developers",
    maintainer_email="segame@example.com",
    description="The operator's view: the facility live over Foxglove's WebSocket protocol, and MCAP recording.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "viewer = segame_viewer.viewer_node:main",
            "recorder = segame_viewer.recorder_node:main",
        ],
        # subcommands of the `segame` CLI (segame_planner.cli loads this group)
        "segame.commands": [
            "trial-report = segame_viewer.trial_report_cli:add_trial_report_parser",
        ],
    },
)
