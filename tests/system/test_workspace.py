"""Checks of the workspace itself: package manifests, ament layout, boom_msgs, pins.

These need the venv that tools/bootstrap.sh builds (catkin_pkg, rclpy, boom_msgs); run them
with `make test` or `.venv/bin/python -m pytest tests/system/test_workspace.py`.
"""

from __future__ import annotations

import ast
import configparser
import importlib.metadata
import re
from pathlib import Path

import pytest
from catkin_pkg.package import InvalidPackage, parse_package, parse_package_string

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
PY_PKGS = ("boom_ros_toolkit", "boom_model", "boom_sensors", "boom_arc_controller",
           "boom_drivers", "boom_plant_sim", "boom_sim", "boom_tools", "boom_bringup")
MSG_PKG = "boom_msgs"
ROS_PACKAGES = {"rclpy", "std_msgs", "sensor_msgs", "diagnostic_msgs", "builtin_interfaces",
                "rosgraph_msgs", "rcl_interfaces", "std_srvs", "lifecycle_msgs",
                "ament_index_python", MSG_PKG}
"""ROS packages a module may import: each must be an exec_depend of its package."""
PYTHON_KEYS = {"numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
               "matplotlib": "python3-matplotlib", "can": "python3-can",
               "serial": "python3-serial"}
"""Python imports and their rosdep keys."""

# Every message: field name -> rosidl type, as specified in docs/BUILD.md and the .msg files.
MESSAGES: dict[str, dict[str, str]] = {
    "RollEstimate": {
        "header": "std_msgs/Header",
        "roll_rad": "double",
        "roll_rate_rad_s": "double",
        "heights_m": "sequence<double>",
        "sensor_positions_m": "sequence<double>",
        "sensor_valid": "sequence<boolean>",
        "valid": "boolean",
        "sensor_status": "sequence<uint8>",
        "held_for_s": "double",
        "sequence": "uint64",
        "tag": "uint64",
    },
    "CylinderSetpoint": {
        "header": "std_msgs/Header",
        "position_m": "double",
        "velocity_m_s": "double",
        "acceleration_m_s2": "double",
        "jerk_m_s3": "double",
        "valid": "boolean",
        "sequence": "uint64",
        "tag": "uint64",
    },
    "CylinderState": {
        "header": "std_msgs/Header",
        "position_m": "double",
        "velocity_m_s": "double",
        "pressure_a_pa": "double",
        "pressure_b_pa": "double",
        "load_pressure_pa": "double",
        "sequence": "uint64",
        "tag": "uint64",
    },
    "ValveCommand": {
        "header": "std_msgs/Header",
        "voltage_v": "double",
        "saturated": "boolean",
        "enabled": "boolean",
        "sequence": "uint64",
        "tag": "uint64",
    },
    "ControllerStatus": {
        "header": "std_msgs/Header",
        "controller": "string",
        "mode": "string",
        "z1_m": "double",
        "z2_m_s": "double",
        "z3": "double",
        "theta_hat": "sequence<double>",
        "control_v": "double",
        "holding": "boolean",
        "hold_reason": "string",
    },
    "PlatformMotion": {
        "header": "std_msgs/Header",
        "roll_rad": "double",
        "pitch_rad": "double",
        "yaw_rad": "double",
        "surge_m": "double",
        "sway_m": "double",
        "heave_m": "double",
    },
    "ViewBatch": {
        "header": "std_msgs/Header",
        "msg_type": "string",
        "fields": "sequence<string>",
        "stamps_ns": "sequence<int64>",
        "values": "sequence<double>",
    },
}


# --- (a) package.xml -----------------------------------------------------------------------


@pytest.mark.parametrize("pkg", (*PY_PKGS, MSG_PKG))
def test_package_xml_parses_and_validates(pkg: str) -> None:
    package = parse_package(str(SRC / pkg / "package.xml"))  # validates, raises if invalid
    assert package.name == pkg
    assert package.package_format == 3
    assert package.version == "0.1.0"
    assert [str(lic) for lic in package.licenses] == ["Apache-2.0"]
    assert package.maintainers
    expected_build_type = "ament_cmake" if pkg == MSG_PKG else "ament_python"
    assert package.get_build_type() == expected_build_type


def _used_packages(pkg: str) -> set[str]:
    """The workspace and ROS packages and rosdep keys that the modules of ``pkg`` import."""
    used: set[str] = set()
    for path in sorted((SRC / pkg / pkg).rglob("*.py")):
        for name in _imports(path):
            top = name.split(".")[0]
            if top != pkg and (top in PY_PKGS or top in ROS_PACKAGES):
                used.add(top)
            elif top in PYTHON_KEYS:
                used.add(PYTHON_KEYS[top])
    return used


@pytest.mark.parametrize("pkg", PY_PKGS)
def test_python_package_dependencies(pkg: str) -> None:
    """package.xml declares what the package imports, and of the workspace only that."""
    package = parse_package(str(SRC / pkg / "package.xml"))
    exec_depends = {d.name for d in package.exec_depends}
    used = _used_packages(pkg)
    if pkg == "boom_bringup":  # it starts the nodes of the registry by module name
        from boom_bringup.registry import NODES

        used |= {n.package for n in NODES}
    assert used - exec_depends == set(), "imported but not an exec_depend"
    assert {d for d in exec_depends if d in PY_PKGS} == {d for d in used if d in PY_PKGS}
    assert {d.name for d in package.test_depends} == {"python3-pytest"}


def test_msg_package_is_a_rosidl_interface_package() -> None:
    package = parse_package(str(SRC / MSG_PKG / "package.xml"))
    assert {"ament_cmake", "rosidl_default_generators"} <= {
        d.name for d in package.buildtool_depends
    }
    assert "rosidl_default_runtime" in {d.name for d in package.exec_depends}
    assert {"std_msgs", "builtin_interfaces"} <= {d.name for d in package.build_depends}
    assert [g.name for g in package.member_of_groups] == ["rosidl_interface_packages"]
    cmake = (SRC / MSG_PKG / "CMakeLists.txt").read_text()
    for msg in MESSAGES:
        assert f'"msg/{msg}.msg"' in cmake
        assert (SRC / MSG_PKG / "msg" / f"{msg}.msg").is_file()


def test_catkin_pkg_refuses_a_bad_maintainer_email() -> None:
    """Trap 2 of docs/BUILD.md: the validation these tests rely on is really on."""
    xml = (SRC / "boom_sensors" / "package.xml").read_text()
    bad = xml.replace("maintainers@example.com", "a@b.c")
    with pytest.raises(InvalidPackage):
        parse_package_string(bad)


# --- (b) ament_python layout ---------------------------------------------------------------


@pytest.mark.parametrize("pkg", PY_PKGS)
def test_ament_python_layout(pkg: str) -> None:
    root = SRC / pkg
    cfg = configparser.ConfigParser()
    assert cfg.read(root / "setup.cfg")
    assert cfg.get("develop", "script_dir") == f"$base/lib/{pkg}"
    assert cfg.get("install", "install_scripts") == f"$base/lib/{pkg}"

    marker = root / "resource" / pkg
    assert marker.is_file()
    assert (root / pkg / "__init__.py").is_file()

    # setup.py installs the marker into the ament index and package.xml into share/<pkg>.
    setup_py = (root / "setup.py").read_text()
    constants = {
        node.value
        for node in ast.walk(ast.parse(setup_py))
        if isinstance(node, ast.Constant) and isinstance(node.value, str)
    }
    assert {"share/ament_index/resource_index/packages", "resource/", "share/"} <= constants
    assert "package.xml" in constants
    assert pkg in constants


def test_boom_sim_console_script_is_declared() -> None:
    scripts = {
        ep.name: ep.value
        for ep in importlib.metadata.entry_points(group="console_scripts")
        if ep.dist is not None and ep.dist.name in PY_PKGS
    }
    assert scripts.get("boom-sim") == "boom_sim.cli:main"


def _imports(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


@pytest.mark.parametrize("pkg", PY_PKGS)
def test_algorithm_modules_do_not_import_rclpy(pkg: str) -> None:
    """Only the *_node.py wrappers and ros_*.py glue may use rclpy (also ruff TID251)."""
    offenders = [
        str(path.relative_to(ROOT))
        for path in sorted((SRC / pkg / pkg).rglob("*.py"))
        if not path.name.endswith("_node.py")
        and not path.name.startswith("ros_")
        and any(name == "rclpy" or name.startswith("rclpy.") for name in _imports(path))
    ]
    assert offenders == []


# --- (c) boom_msgs from the venv -----------------------------------------------------------


@pytest.mark.parametrize("name", sorted(MESSAGES))
def test_message_fields(name: str) -> None:
    import boom_msgs.msg

    cls = getattr(boom_msgs.msg, name)
    assert cls.get_fields_and_field_types() == MESSAGES[name]


def test_messages_round_trip_through_cdr() -> None:
    from builtin_interfaces.msg import Time
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import Header

    from boom_msgs.msg import (
        ControllerStatus,
        CylinderSetpoint,
        CylinderState,
        PlatformMotion,
        RollEstimate,
        ValveCommand,
    )

    header = Header(stamp=Time(sec=12, nanosec=345), frame_id="boom")
    samples = [
        RollEstimate(
            header=header,
            roll_rad=-0.0125,
            roll_rate_rad_s=0.5,
            heights_m=[0.52, 0.48, 0.61],
            sensor_positions_m=[12.0, 0.0, -12.0],
            sensor_valid=[True, False, True],
            valid=True,
        ),
        CylinderSetpoint(
            header=header,
            position_m=0.01,
            velocity_m_s=-0.02,
            acceleration_m_s2=0.3,
            jerk_m_s3=-4.0,
        ),
        CylinderState(
            header=header,
            position_m=0.015,
            velocity_m_s=0.001,
            pressure_a_pa=8.0e6,
            pressure_b_pa=2.5e6,
            load_pressure_pa=6.5e6,
        ),
        ValveCommand(header=header, voltage_v=-7.5, saturated=False, enabled=True),
        ControllerStatus(
            header=header,
            controller=ControllerStatus.CONTROLLER_ARC,
            mode="running",
            z1_m=1e-4,
            z2_m_s=-2e-3,
            z3=150.0,
            theta_hat=[1.0, 2.5, -0.25],
            control_v=3.3,
        ),
        PlatformMotion(
            header=header,
            roll_rad=0.02,
            pitch_rad=-0.01,
            yaw_rad=0.0,
            surge_m=0.1,
            sway_m=-0.05,
            heave_m=0.03,
        ),
    ]
    for msg in samples:
        back = deserialize_message(serialize_message(msg), type(msg))
        assert back == msg, type(msg).__name__
    assert back.header.frame_id == "boom"
    assert samples[0].sensor_valid == [True, False, True]


def test_controller_constants() -> None:
    from boom_msgs.msg import ControllerStatus

    assert (
        ControllerStatus.CONTROLLER_ARC,
        ControllerStatus.CONTROLLER_PI,
        ControllerStatus.CONTROLLER_PASSIVE,
    ) == ("arc", "pi", "passive")


# --- requirements --------------------------------------------------------------------------


def _pins(path: Path) -> dict[str, str]:
    pins: dict[str, str] = {}
    for raw in path.read_text().splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        match = re.fullmatch(r"([A-Za-z0-9._-]+)(\[[^\]]*\])?==([^\s;]+)", line)
        assert match, f"{path.name}: not pinned with ==: {raw!r}"
        pins[re.sub(r"[-_.]+", "-", match.group(1)).lower()] = match.group(3)
    return pins


def test_direct_pins_agree_with_constraints() -> None:
    """Catches a pin changed without re-running tools/lock.sh."""
    req = ROOT / "requirements"
    constraints = _pins(req / "constraints.txt")
    for name in ("runtime.txt", "build.txt", "dev.txt"):
        for dist, version in _pins(req / name).items():
            assert constraints.get(dist) == version, f"{name}: {dist}=={version}"


def test_test_files_take_disjoint_ros_domain_slices() -> None:
    """tests/domains.py: no two test files may share a ROS domain id."""
    import itertools
    import re

    slices = []
    for f in sorted((ROOT / "tests").rglob("*.py")):
        for m in re.finditer(r"domain_ids\((\d+), (\d+)\)", f.read_text()):
            slices.append((int(m[1]), int(m[2]), f.name))
    assert len(slices) >= 10
    slices.sort()
    for (o1, n1, f1), (o2, _n2, f2) in itertools.pairwise(slices):
        assert o1 + n1 <= o2, f"{f1} ({o1}+{n1}) overlaps {f2} (from {o2})"
