from glob import glob

from setuptools import find_packages, setup

package_name = "segame_sim"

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
    description="The sim node (world, drone, cameras with video, ground truth), fake Reolink and ONVIF cameras.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "interface_echo = segame_sim.interface_echo_node:main",
            "fake_reolink = segame_sim.fakes.reolink:main",
            "fake_onvif = segame_sim.fakes.onvif:main",
            "sim = segame_sim.sim_node:main",
            "fake_vehicle = segame_sim.fakes.vehicle:main",
            "fake_crazyflie = segame_sim.fakes.crazyflie:main",
        ],
    },
)
