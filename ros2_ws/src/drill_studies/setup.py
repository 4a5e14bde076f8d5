from setuptools import find_packages, setup

package_name = "drill_studies"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["atlases/*.yaml", "templates/*.md", "scorecard_set/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="drill-sim maintainers",
    maintainer_email="drill-sim@example.org",
    description=("Studies of the drill-string simulator: atlas, paper reproduction, robustness, "
                 "strings, benchmarks, reliability."),
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "paper = drill_studies.paper:main",
            "bench = drill_studies.bench:main",
            "beyond = drill_studies.beyond:main",
            "reliability = drill_studies.reliability:main",
            "atlas = drill_studies.atlas:main",
            "scorecard = drill_studies.scorecard:main",
            "sensing = drill_studies.sensing_study:main",
            "robustness = drill_studies.robustness:main",
            "strings_doc = drill_studies.strings_doc:main",
            "hostile = drill_studies.hostile:main",
        ],
    },
)
