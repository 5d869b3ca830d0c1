from glob import glob

from setuptools import find_packages, setup

package_name = "segame_ptz"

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
    description="PTZ driver node (Reolink HTTP, ONVIF) and camera calibration.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "ptz_driver = segame_ptz.ptz_driver_node:main",
            "ptz_calibrate = segame_ptz.calibration_cli:main",
        ],
    },
)
