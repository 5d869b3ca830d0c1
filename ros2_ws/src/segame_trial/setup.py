from setuptools import find_packages, setup

package_name = "segame_trial"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    tests_require=["pytest"],
    zip_safe=True,
    maintainer="segame developers",
    maintainer_email="segame@example.com",
    description="Scores sightings against truth (detection probability with Wilson intervals) and fits the "
    "detection model to the detector's hit/miss record (`segame calibrate-model`).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "trial_plan = segame_trial.plan_node:main",
        ],
        # subcommands of the `segame` CLI (segame_planner.cli loads this group)
        "segame.commands": [
            "calibrate-model = segame_trial.calibrate_cli:add_calibrate_parser",
            "trial = segame_trial.trial_cli:add_trial_parser",
        ],
    },
)
