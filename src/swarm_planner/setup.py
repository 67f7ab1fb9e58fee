from setuptools import find_packages, setup

package_name = "swarm_planner"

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
    maintainer="UAV swarm team",
    maintainer_email="swarm@example.org",
    description="Swarm path planning: PSO, VPPSO, FO-VPPSO and FO-PSO, the mission cost model and the planner node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "planner_node = swarm_planner.planner_node:main",
        ],
    },
)
