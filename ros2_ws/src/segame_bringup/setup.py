from glob import glob

from setuptools import find_packages, setup

package_name = "segame_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", glob("config/*.yaml") + glob("config/*.json")),
    ],
    install_requires=["setuptools"],
    tests_require=["pytest"],
    zip_safe=True,
    maintainer="segame developers",
    maintainer_email="segame@example.com",
    description="Starts a facility from one description file, each node as its own process; stops it in reverse.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "segame_facility = segame_bringup.cli:main",
        ],
    },
)
