"""The learning core imports with ROS, pymunk and the other shell dependencies absent."""

from __future__ import annotations

import ast
import pathlib
import subprocess
import sys
import sysconfig

CORE = pathlib.Path(__file__).resolve().parents[2] / "src" / "social_foraging" / "core"
BLOCKED = ("rclpy", "pymunk", "mcap", "mcap_ros2", "rosbags", "yaml", "matplotlib", "tqdm",
           "social_foraging_interfaces", "std_msgs", "geometry_msgs")

IMPORT_ALL_WITH_BLOCKER = f"""
import importlib, pkgutil, sys

class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in {BLOCKED!r}:
            raise ImportError('blocked for this test: ' + name)
        return None

sys.meta_path.insert(0, Blocker())
import social_foraging.core as core
names = [m.name for m in pkgutil.walk_packages(core.__path__, 'social_foraging.core.')]
for name in names:
    importlib.import_module(name)
leaked = sorted(m for m in sys.modules if m.split('.')[0] in {BLOCKED!r})
assert not leaked, leaked
print(len(names))
"""


def test_core_imports_without_ros_or_pymunk():
    out = subprocess.run([sys.executable, "-c", IMPORT_ALL_WITH_BLOCKER], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip().splitlines()[-1]) == len(list(CORE.glob("*.py"))) - 1


def test_the_blocker_really_blocks():
    # The same blocker must make an rclpy import fail, or the test above proves nothing.
    code = IMPORT_ALL_WITH_BLOCKER.split("import social_foraging.core")[0] + "import rclpy\n"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode != 0 and "blocked for this test: rclpy" in out.stderr


def _top_level_imports(path: pathlib.Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_core_source_names_only_stdlib_numpy_numba():
    allowed = set(sys.stdlib_module_names) | {"numpy", "numba", "social_foraging"}
    for path in sorted(CORE.glob("*.py")):
        foreign = _top_level_imports(path) - allowed
        assert not foreign, f"{path.name} imports {sorted(foreign)}"
    assert sysconfig.get_paths()  # stdlib list comes from this interpreter


def test_robot_behaviour_loads_no_physics_engine():
    # A robot only observes the world: its agent and controller must run without pymunk.
    code = IMPORT_ALL_WITH_BLOCKER.split("import social_foraging.core")[0].replace(
        repr(BLOCKED), repr(("pymunk", "rclpy"))) + (
        "import social_foraging.robot.agent, social_foraging.robot.go_to_goal, social_foraging.world.entity_view\n"
        "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr
