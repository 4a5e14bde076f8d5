from setuptools import find_packages, setup

package_name = "drill_example_controller"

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
    description="A controller node written from docs/controller_contract.md alone, and broken "
                "variants of it.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["my_pi = drill_example_controller.my_pi:main",
                                      "broken_pi = drill_example_controller.broken:main"]},
)
