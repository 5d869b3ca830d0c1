from glob import glob

from setuptools import find_packages, setup

package_name = "segame_tracker"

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
    description="Fuses every camera's drone sightings into 3-D tracks (triangulation, constant-velocity filter).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "tracker = segame_tracker.tracker_node:main",
        ],
    },
)
