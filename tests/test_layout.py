"""The package layout: one package per role, imports one way, every executable registered.

Core packages (planning, agent, world) never import the bring-up or analysis packages;
bring-up never imports analysis. Every first-party package a module imports is declared in its
package.xml. A real (non-symlink) colcon build of the workspace installs every console_script
of every package under lib/<package>/ (where ``ros2 run`` looks) and the configuration under
share/swarm_bringup/config.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from conftest import REPO

SRC = REPO / "src"
CORE = ("swarm_planner", "uav_agent", "world_sim")
# which workspace packages each package may import (the direction of the layers)
ALLOWED = {
    "world_sim": {"world_sim", "swarm_msgs", "swarm_topics", "swarm_node"},
    "uav_agent": {"uav_agent", "world_sim", "swarm_msgs", "swarm_topics", "swarm_node"},
    "swarm_planner": {"swarm_planner", "world_sim", "swarm_msgs", "swarm_topics", "swarm_node"},
    "swarm_bringup": {"swarm_bringup", *CORE, "swarm_msgs", "swarm_topics", "swarm_node"},
    "swarm_analysis": {"swarm_analysis", "swarm_bringup", *CORE, "swarm_msgs", "swarm_topics", "swarm_node"},
}
WORKSPACE = {"swarm_msgs", "swarm_topics", "swarm_node", "swarm_planner", "uav_agent", "world_sim", "swarm_bringup",
             "swarm_analysis"}
PYTHON_PACKAGES = tuple(ALLOWED)


def imported_workspace_packages(path: Path) -> set[str]:
    """Top-level workspace package names imported anywhere in a module (also inside functions)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        found |= {name.split(".")[0] for name in names} & WORKSPACE
    return found


def modules_of(package: str) -> list[Path]:
    root = SRC / package
    return sorted(p for p in root.rglob("*.py") if "build" not in p.parts)


def exec_depends(package: str) -> set[str]:
    tree = ET.parse(SRC / package / "package.xml")
    return {element.text.strip() for element in tree.getroot() if element.tag in ("exec_depend", "depend")}


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_imports_run_one_way(package: str) -> None:
    wrong = {}
    for module in modules_of(package):
        bad = imported_workspace_packages(module) - ALLOWED[package]
        if bad:
            wrong[str(module.relative_to(REPO))] = sorted(bad)
    assert not wrong, f"{package} imports packages above it: {wrong}"


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_package_xml_declares_every_imported_workspace_package(package: str) -> None:
    imported = set().union(*(imported_workspace_packages(m) for m in modules_of(package))) - {package}
    # swarm_topics and swarm_node ship in swarm_msgs
    imported = {"swarm_msgs" if name in ("swarm_topics", "swarm_node") else name for name in imported}
    assert imported <= exec_depends(package), f"{package}/package.xml lacks {sorted(imported - exec_depends(package))}"


def console_scripts(package: str) -> list[str]:
    text = (SRC / package / "setup.py").read_text()
    return re.findall(r'"([a-z_]+) = [a-z_.]+:main"', text)


@pytest.mark.slow
@pytest.mark.ros
def test_a_real_build_registers_every_executable_and_installs_the_configuration(tmp_path: Path) -> None:
    venv = Path(sys.prefix)
    env = dict(os.environ, AMENT_PREFIX_PATH=f"{venv}:{os.environ.get('AMENT_PREFIX_PATH', '')}",
               CMAKE_PREFIX_PATH=f"{venv}:{os.environ.get('CMAKE_PREFIX_PATH', '')}")
    build = subprocess.run(
        ["colcon", "--log-base", str(tmp_path / "log"), "build", "--base-paths", str(SRC),
         "--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install"),
         "--cmake-args", "-DBUILD_TESTING=OFF", f"-DPython3_EXECUTABLE={sys.executable}"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    install = tmp_path / "install"
    for package in PYTHON_PACKAGES:
        index = install / package / "share" / "ament_index" / "resource_index" / "packages" / package
        assert index.is_file(), f"{package} not registered in the ament index"
        scripts = console_scripts(package)
        assert scripts, f"{package} has no console_scripts"
        for script in scripts:
            executable = install / package / "lib" / package / script
            assert executable.is_file() and os.access(executable, os.X_OK), f"ros2 run {package} {script}: missing"
    share = install / "swarm_bringup" / "share" / "swarm_bringup"
    assert sorted(p.name for p in (share / "config").iterdir()) == sorted(p.name for p in (SRC / "swarm_bringup" /
                                                                                           "config").iterdir())
    assert (share / "launch" / "swarm.launch.py").is_file()
    # the installed launcher finds its configuration in share/, not in the source tree
    source = subprocess.run(
        ["bash", "-c", f"source {install / 'setup.bash'} && python -c "
                       "'import swarm_bringup; print(swarm_bringup.CONFIG_DIR)'"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert source.returncode == 0, source.stderr
    assert Path(source.stdout.strip()) == share / "config"
