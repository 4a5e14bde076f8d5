from glob import glob

from setuptools import find_packages, setup

package_name = "drill_tools"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/layouts", glob("layouts/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="drill-sim maintainers",
    maintainer_email="drill-sim@example.org",
    description="Run tools of the drill-string simulator: MCAP recorder, replay, reports, bag "
                "recovery, live view.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "record = drill_tools.recorder_node:main",
            "replay = drill_tools.replay_node:main",
            "report = drill_tools.report:main",
            "bag_recover = drill_tools.bag_recover:main",
            "live = drill_tools.live_node:main",
        ],
    },
)
