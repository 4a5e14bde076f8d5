from glob import glob

from setuptools import find_packages, setup

package_name = "drill_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["scenarios/*.yaml", "atlases/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.xml")),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
        ("share/" + package_name + "/layouts", glob("layouts/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="drill-sim maintainers",
    maintainer_email="drill-sim@example.org",
    description="Scenarios, orchestration, MCAP recording, replay and reports for the drill-string simulator.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "scenario = drill_bringup.scenario_runner:main",
            "paper = drill_bringup.paper:main",
            "record = drill_bringup.recorder_node:main",
            "replay = drill_bringup.replay_node:main",
            "report = drill_bringup.report:main",
            "bag_recover = drill_bringup.bag_recover:main",
            "hil_regression = drill_bringup.hil_regression:main",
            "bench = drill_bringup.bench:main",
            "beyond = drill_bringup.beyond:main",
            "reliability = drill_bringup.reliability:main",
            "atlas = drill_bringup.atlas:main",
            "robustness = drill_bringup.robustness:main",
            "live = drill_bringup.live_node:main",
            "strings_doc = drill_bringup.strings_doc:main",
            "hostile = drill_bringup.hostile:main",
        ],
    },
)
