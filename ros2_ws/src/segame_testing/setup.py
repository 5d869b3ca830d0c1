from setuptools import find_packages, setup

package_name = "segame_testing"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="segame developers",
    maintainer_email="segame@example.com",
    description="Helpers the tests and benches share: solver test sites, an independent attacker.",
    license="Apache-2.0",
)
