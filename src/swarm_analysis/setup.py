from setuptools import find_packages, setup

package_name = "swarm_analysis"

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
    description="Analysis of the swarm: run reports, figures, the Table 1 and Table 6 campaigns, every benchmark.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "swarm_bench = swarm_analysis.bench:main",
            "swarm_demo = swarm_analysis.demo:main",
            "swarm_plan = swarm_analysis.campaign_table6:main",
            "swarm_report = swarm_analysis.report:main",
            "swarm_sweep = swarm_analysis.sweep:main",
        ],
    },
)
