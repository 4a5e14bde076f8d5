"""The workspace: built from the pinned wheels, messages cross processes, executables where ros2
run looks."""
import ast
import os
import re
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "ros2_ws" / "src"
PY_PACKAGES = ["drill_plant", "drill_controller", "drill_tools", "drill_bringup", "drill_studies"]


def _setup_py_entry_points(pkg):
    tree = ast.parse((SRC / pkg / "setup.py").read_text())
    src = (SRC / pkg / "setup.py").read_text()
    names = re.findall(r'"([a-z_0-9]+) = ' + pkg + r'\.', src)
    laws = next((ast.literal_eval(n.value) for n in ast.walk(tree)
                 if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "LAWS"), [])
    return names + laws


def test_requirements_are_all_pinned_to_one_distro():
    lines = [ln.strip() for ln in (ROOT / "requirements.txt").read_text().splitlines()
             if ln.strip() and not ln.startswith("#")]
    assert lines and all(re.fullmatch(r"[A-Za-z0-9_.\-]+==[^=\s]+", ln) for ln in lines), lines
    assert not any(ln.startswith("ros-jazzy-") for ln in lines), "mixing distros"
    assert any(ln.startswith("ros-rclpy==") for ln in lines)


def test_every_package_is_installed_by_colcon():
    install = ROOT / "ros2_ws" / "install"
    for pkg in ["drill_msgs", *PY_PACKAGES]:
        marker = install / pkg / "share/ament_index/resource_index/packages" / pkg
        assert marker.exists(), f"{pkg} not installed (run scripts/setup.sh)"


@pytest.mark.parametrize("pkg", PY_PACKAGES)
def test_console_scripts_are_where_ros2_run_looks(pkg):
    from drill_bringup.processes import find_executable
    names = _setup_py_entry_points(pkg)
    assert names, f"no console scripts parsed for {pkg}"
    for exe in names:
        path = find_executable(pkg, exe)
        assert path == ROOT / "ros2_ws/install" / pkg / "lib" / pkg / exe


def test_unknown_executable_gives_a_clear_error():
    from drill_bringup.processes import ExecutableNotFound, find_executable
    with pytest.raises(ExecutableNotFound, match="no executable 'nope'"):
        find_executable("drill_plant", "nope")
    with pytest.raises(ExecutableNotFound, match="not found"):
        find_executable("no_such_pkg", "plant")


@pytest.mark.parametrize("pkg", ["drill_msgs", *PY_PACKAGES])
def test_package_metadata_is_consistent(pkg):
    xml = ET.parse(SRC / pkg / "package.xml").getroot()
    assert xml.get("format") == "3"
    assert xml.findtext("name") == pkg
    deps = {e.text for e in xml if e.tag in ("depend", "exec_depend", "build_depend")}
    if pkg == "drill_msgs":
        assert "std_msgs" in deps
        return
    setup = (SRC / pkg / "setup.py").read_text()
    assert f'package_name = "{pkg}"' in setup
    assert f'version="{xml.findtext("version")}"' in setup
    test_deps = deps | {e.text for e in xml if e.tag == "test_depend"}
    for folder, declared in ((SRC / pkg / pkg, deps), (SRC / pkg / "test", test_deps)):
        code = "\n".join(p.read_text() for p in folder.glob("*.py"))
        for dep in ("rclpy", "drill_msgs", *PY_PACKAGES, "std_msgs", "std_srvs", "rosgraph_msgs",
                    "rcl_interfaces"):
            if re.search(rf"^\s*(from|import) {dep}\b", code, re.M) and dep != pkg:
                assert dep in declared, (
                    f"{pkg} imports {dep} in {folder.name}/ but package.xml does not declare it")


@pytest.mark.parametrize("pkg", PY_PACKAGES)
def test_dependencies_point_one_way(pkg):
    """plant <- controller <- tools <- bringup <- studies: a package imports only those before
    it."""
    xml = ET.parse(SRC / pkg / "package.xml").getroot()
    declared = {e.text for e in xml
                if e.tag in ("depend", "exec_depend", "build_depend", "test_depend")}
    later = PY_PACKAGES[PY_PACKAGES.index(pkg) + 1:]
    assert not declared & set(
        later), f"{pkg} depends on {sorted(declared & set(later))}, which come after it"
    for folder in (SRC / pkg / pkg, SRC / pkg / "test"):
        for f in folder.rglob("*.py"):
            used = set(re.findall(r"^\s*(?:from|import) (drill_\w+)", f.read_text(),
                                  re.M)) & set(later)
            assert not used, f"{f.relative_to(SRC)} imports {sorted(used)}, which come after {pkg}"


@pytest.mark.ros
def test_drill_state_crosses_processes_intact():
    import rclpy
    from drill_msgs.msg import DrillState
    from drill_bringup.processes import node_env, stop

    sys.path.insert(0, str(Path(__file__).parent))
    from helpers_pub_state import known_state

    proc = subprocess.Popen([sys.executable, str(Path(__file__).parent / "helpers_pub_state.py")],
                            env=node_env(), start_new_session=True)
    got = []
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("test_receiver", context=ctx)
        node.create_subscription(DrillState, "/drill/state", got.append, 10)
        from rclpy.executors import SingleThreadedExecutor
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        deadline = time.monotonic() + 15
        while not got and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        ex.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
        stop(proc)
    assert got, "no DrillState received within 15 s"
    assert got[0] == known_state()
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_a_domain_another_test_session_holds_is_not_taken(tmp_path):
    import conftest
    domain = 9999  # no test session uses it (they take 1..231): only this test locks it
    held = subprocess.Popen([sys.executable, "-c", (
        "import sys; sys.path.insert(0, %r); import conftest; lock = "
        "conftest._reserve_domain(%d); print(lock is not None, flush=True); "
        "sys.stdin.read()") % (str(ROOT), domain)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert held.stdout.readline().strip() == "True", (
            "the other session could not take the domain")
        assert conftest._reserve_domain(domain) is None
    finally:
        held.stdin.close()  # the other session ends: the kernel drops its lock
        held.wait(30)
    mine = conftest._reserve_domain(domain)
    assert mine is not None
    mine.close()
