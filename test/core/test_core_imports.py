"""Every core module imports with rclpy, pymunk (and yaml) unimportable."""

import pkgutil
import subprocess
import sys
from pathlib import Path

import social_foraging.core

BLOCKER = """
import sys
class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('rclpy', 'pymunk', 'yaml', 'rosbags', 'mcap', 'matplotlib'):
            raise ImportError('blocked: ' + name)
        return None
sys.meta_path.insert(0, Blocker())
import importlib
for name in {names!r}:
    importlib.import_module(name)
import social_foraging.core.kernels as k
k.fast()
print('ok')
"""


def test_core_imports_without_ros_or_physics():
    names = ["social_foraging.core." + m.name for m in pkgutil.iter_modules(social_foraging.core.__path__)]
    assert "social_foraging.core.trainer" in names
    src = str(Path(social_foraging.core.__file__).resolve().parents[2])
    out = subprocess.run([sys.executable, "-c", BLOCKER.format(names=names)], capture_output=True, text=True,
                         env={"PYTHONPATH": src, "PATH": "/usr/bin:/bin"}, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
