from glob import glob

from setuptools import find_packages, setup

package_name = "drill_controller"
LAWS = ["constant", "smc1", "smc2", "smc3", "baseline", "stiff_pi", "soft_torque", "z_torque"]

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["paper_gains.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="drill-sim maintainers",
    maintainer_email="drill-sim@example.org",
    description="Drill-string controllers (SMC I/II/III, baseline, industrial) as ROS 2 nodes "
                "over ROS-free laws.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [f"{law} = drill_controller.controller_node:main_{law}" for law in LAWS]
        + ["law = drill_controller.controller_node:main_law",
           "observer = drill_controller.observer_node:main"],
    },
)
