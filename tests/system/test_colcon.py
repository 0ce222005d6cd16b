"""colcon builds the workspace against the project venv, and every executable lands where
``ros2 run <pkg> <exe>`` looks for it (install/<pkg>/lib/<pkg>/<exe>) and starts.

"Starts" is checked without timing, twice: each node started with one invalid parameter must
exit with status 2 and a message naming that parameter (it imported, parsed its parameters
and validated them); started with its config/<exe>.yaml, its node must join the ROS graph and
SIGINT must end it with status 0. The console tools print their help.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from boom_bringup.registry import NODES as REGISTRY
from domains import domain_ids
from subprocs import start, stop_when_ready

ROOT = Path(__file__).resolve().parents[2]
DOMAIN = next(domain_ids(90, 1))
VENV = Path(sys.prefix)

BAD_PARAM = {
    "roll_estimator": ("sensor_positions_m", "[13.0]"),
    "height_sensor": ("max_range_m", "0.01"),
    "cylinder_sensor": ("sim_position_m", "0.5"),
    "setpoint": ("stroke_limit_m", "0.5"),
    "controller": ("controller", "lqr"),
    "command_mux": ("failover_s", "0.0"),
    "rerun_view": ("rate_hz", "0.0"),
    "recorder": ("max_bag_size_mb", "-1.0"),
    "replay": ("rate", "0.0"),
    "valve_driver": ("max_voltage_v", "20.0"),
    "plant_sim": ("lockstep_timeout_s", "-1.0"),
}
"""Per node of the registry: one parameter and a value its schema refuses."""
EXECUTABLES = {(n.package, n.executable): n.name for n in REGISTRY}
"""(package, executable) of every node of the registry -> node name."""
TOOLS = (("boom_sim", "boom-sim"), ("boom_bringup", "boom_graph"), ("boom_bringup", "boom-bag"),
         ("boom_bringup", "boom-params"), ("boom_tools", "boom-report"))
"""The command-line tools, by package."""


def _sourced_env(install: Path, **extra: str) -> dict[str, str]:
    """The environment ``source install/setup.bash`` gives: every package's prefix and
    Python path first, then the venv's."""
    prefixes = sorted(p for p in install.iterdir() if (p / "share").is_dir())
    site = [str(p / "lib" / f"python{sys.version_info[0]}.{sys.version_info[1]}" /
                "site-packages") for p in prefixes]
    return dict(os.environ, AMENT_PREFIX_PATH=":".join([*map(str, prefixes), str(VENV)]),
                PYTHONPATH=":".join(site), **extra)


def test_registry_and_bad_parameters_cover_the_same_nodes() -> None:
    assert sorted(BAD_PARAM) == sorted(EXECUTABLES.values())


@pytest.fixture(scope="module")
def install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    colcon = VENV / "bin" / "colcon"
    assert colcon.exists(), "colcon is installed by requirements/dev.txt"
    work = tmp_path_factory.mktemp("colcon")
    shutil.copytree(ROOT / "src", work / "src")
    env = dict(os.environ, PATH=f"{VENV / 'bin'}:{os.environ['PATH']}",
               AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV))
    proc = subprocess.run(
        [str(colcon), "build", "--base-paths", "src",
         "--cmake-args", "-DBUILD_TESTING=OFF", f"-DPython3_EXECUTABLE={VENV / 'bin' / 'python'}"],
        cwd=work, env=env, capture_output=True, text=True, timeout=900,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return work / "install"


@pytest.mark.parametrize(("pkg", "exe"), sorted(EXECUTABLES))
def test_node_executable_is_where_ros2_run_looks_and_starts(
    install: Path, pkg: str, exe: str
) -> None:
    path = install / pkg / "lib" / pkg / exe
    assert path.is_file() and os.access(path, os.X_OK), f"{path} missing"
    assert (install / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).exists()
    assert (install / pkg / "share" / pkg / "package.xml").exists()
    name, value = BAD_PARAM[EXECUTABLES[(pkg, exe)]]
    proc = subprocess.run([str(path), "--ros-args", "-p", f"{name}:={value}"],
                          capture_output=True, text=True, timeout=120,
                          env=_sourced_env(install, ROS_DOMAIN_ID=str(DOMAIN)), cwd=ROOT)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert name in proc.stderr


@pytest.mark.parametrize(("pkg", "exe"), TOOLS)
def test_console_tools_are_installed_and_print_help(install: Path, pkg: str, exe: str) -> None:
    path = install / pkg / "lib" / pkg / exe
    assert path.is_file()
    proc = subprocess.run([str(path), "--help"], capture_output=True, text=True, timeout=120,
                          env=_sourced_env(install))
    assert proc.returncode == 0, proc.stderr
    assert "usage" in proc.stdout.lower()


def test_boom_msgs_interfaces_are_installed(install: Path) -> None:
    share = install / "boom_msgs" / "share" / "boom_msgs" / "msg"
    for name in ("RollEstimate", "CylinderSetpoint", "CylinderState", "ValveCommand",
                 "ControllerStatus", "PlatformMotion", "PlantTruth"):
        assert (share / f"{name}.msg").exists(), name


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Test 1 (ARC, 21 s: its index window is 20 s) as a bag, every 20th period."""
    from boom_plant_sim.scenario import load_scenario
    from boom_sim.simulate import simulate
    from boom_tools.traces import from_simulation, write_bag

    scenario = load_scenario(ROOT / "scenarios" / "paper_tc1.yaml")
    result = simulate(scenario, "arc", duration_s=21.0)
    bag = tmp_path_factory.mktemp("replay") / "tc1"
    write_bag(bag, from_simulation(result, scenario, "arc", duration_s=21.0), every=20)
    return bag


@pytest.mark.parametrize(("pkg", "exe"), sorted(EXECUTABLES))
def test_node_executable_runs_with_its_config_and_stops_cleanly_on_ctrl_c(
    install: Path, pkg: str, exe: str, tmp_path: Path, small_bag: Path,
) -> None:
    """Each node, as ``ros2 run`` starts it with ``--params-file config/<exe>.yaml``: its node
    joins the ROS graph, and SIGINT (Ctrl-C) ends it with exit status 0."""
    extra = {"recorder": ["-p", f"bag:={tmp_path / 'bag'}"],
             "replay": ["-p", f"bag:={small_bag}", "-p", "loop:=true"],
             "rerun_view": ["-p", f"rrd_path:={tmp_path / 'view.rrd'}"]}.get(exe, [])
    path = install / pkg / "lib" / pkg / exe
    # the config file as installed (share/boom_bringup/config), run from elsewhere than the
    # checkout: the plant finds its scenario by name in its own share
    params = install / "boom_bringup" / "share" / "boom_bringup" / "config" / f"{exe}.yaml"
    assert params.is_file()
    env = _sourced_env(install, ROS_DOMAIN_ID=str(DOMAIN))
    proc = start([str(path), "--ros-args", "--params-file", str(params), *extra], tmp_path,
                 tmp_path, **{k: v for k, v in env.items() if k in ("AMENT_PREFIX_PATH",
                                                                     "PYTHONPATH",
                                                                     "ROS_DOMAIN_ID")})
    out, err = stop_when_ready(proc, tmp_path, DOMAIN,
                               lambda probe: lambda: exe in probe.get_node_names(),
                               signal.SIGINT)  # up to 2 min for discovery
    assert proc.returncode == 0, out + err
    assert "Traceback" not in err, err
