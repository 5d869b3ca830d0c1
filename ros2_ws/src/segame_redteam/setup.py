from glob import glob

from setuptools import find_packages, setup

package_name = "segame_redteam"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    tests_require=["pytest"],
    zip_safe=True,
    maintainer="segame developers",
    maintainer_email="segame@example.com",
    description="The red team: fly the plan's attacker path on the sweep clock over MAVLink or CRTP, truth from "
                "the vehicle's telemetry.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "redteam = segame_redteam.redteam_node:main",
        ],
    },
)
