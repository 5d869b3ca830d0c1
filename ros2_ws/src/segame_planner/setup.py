from glob import glob

from setuptools import find_packages, setup

package_name = "segame_planner"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/sites", glob("sites/*.yaml")),
        (f"share/{package_name}/config", glob("config/*.yaml")),
    ],
    scripts=["bin/segame"],  # a plain launcher (bin/segame says why), beside the node's console script
    install_requires=["setuptools"],
    tests_require=["pytest"],
    zip_safe=True,
    maintainer="segame developers",
    maintainer_email="segame@example.com",
    description="Surveillance-evasion game solver, segame CLI and planner node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "planner = segame_planner.planner_node:main",
        ],
        "segame.commands": [
            "export = segame_planner.export_cli:add_export_parser",
            "montecarlo = segame_planner.montecarlo.cli:add_montecarlo_parser",
        ],
    },
)
