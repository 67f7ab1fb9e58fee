from glob import glob

from setuptools import find_packages, setup

package_name = "swarm_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="UAV swarm team",
    maintainer_email="swarm@example.org",
    description="Bring-up of the whole swarm: launch file, configuration, launcher, run monitor, bag recorder, "
                "bag player, Foxglove bridge.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "foxglove_bridge = swarm_bringup.foxglove_bridge:main",
            "recorder_node = swarm_bringup.recorder_node:main",
            "run_monitor = swarm_bringup.run_monitor:main",
            "swarm_play = swarm_bringup.bag_player:main",
            "swarm_run = swarm_bringup.launcher:main",
        ],
    },
)
