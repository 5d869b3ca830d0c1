from setuptools import find_packages, setup

package_name = "segame_scenegen"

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
    description="A second scene generator for the detector (panorama, quadrotor, birds, optics, codec); data splits.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["segame_scenegen = segame_scenegen.cli:main"]},
)
