from glob import glob

from setuptools import Extension, find_packages, setup

package_name = "drill_plant"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["presets/*.yaml", "strings/*.yaml"]},
    # the compiled core: integrator, control-law kernels and the batched closed loop (required)
    ext_modules=[Extension("drill_plant._hybrid_core", ["drill_plant/_hybrid_core.c"],
                           depends=["drill_plant/_control_laws.h", "drill_plant/_batch_steps.h"],
                           extra_compile_args=["-O2", "-std=c99"])],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="drill-sim maintainers",
    maintainer_email="drill-sim@example.org",
    description="Lumped-parameter drill-string plant with exact stick/slip friction (ROS 2 node + "
                "ROS-free core).",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "plant = drill_plant.plant_node:main",
            "bifurcation = drill_plant.bifurcation:main",
            "open_loop = drill_plant.open_loop:main",
            "modes = drill_plant.modes:main",
            "telemetry = drill_plant.telemetry_node:main",
        ],
    },
)
