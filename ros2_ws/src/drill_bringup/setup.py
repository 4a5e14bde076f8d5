from glob import glob

from setuptools import find_packages, setup

package_name = "drill_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["scenarios/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.xml")),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="drill-sim maintainers",
    maintainer_email="drill-sim@example.org",
    description="Bringup of the drill-string simulator: launch file, configuration, scenarios and "
                "the scenario runner.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "scenario = drill_bringup.scenario_runner:main",
            "hil_regression = drill_bringup.hil_regression:main",
            "conformance = drill_bringup.conformance:main",
        ],
    },
)
