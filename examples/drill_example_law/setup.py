from setuptools import find_packages, setup

package_name = "drill_example_law"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="drill-sim maintainers",
    maintainer_email="drill-sim@example.org",
    description="Example plugin control law for the drill simulator.",
    license="Apache-2.0",
    tests_require=["pytest"],
    # the one line that makes the law known by name to every harness of the simulator
    entry_points={"drill_controller.laws": ["damped_pi = drill_example_law.law:DampedSpeedPI"]},
)
