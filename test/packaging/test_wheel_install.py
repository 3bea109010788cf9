"""The wheel as a user installs it: a fresh venv outside the checkout, the pinned dependencies, no ROS."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow

# Run from a directory with no checkout in sight: both environments reset and step, then a study of every
# scenario and the ablation writes its report, at the smallest size that runs every step (what the wheel
# holds and finds does not depend on the size; the quick study's contents are test_reproduce_script's). The
# kernels run as the plain Python twins (NUMBA_DISABLE_JIT): this checks what the wheel holds and finds;
# compiling them in a fresh venv (a minute) is what the rest of the suite checks already.
USER_SESSION = """
import sys
from social_foraging.envs import foraging_v0, physical_v0
env = foraging_v0.env()
env.reset(seed=0)
agent = env.agent_selection
mask = env.observe(agent)["action_mask"]
env.step(int(mask.nonzero()[0][0]))
parallel = physical_v0.parallel_env()
observations, _ = parallel.reset(seed=0)
actions = {a: int(o["action_mask"].nonzero()[0][0]) for a, o in observations.items()}
parallel.step(actions)
from social_foraging.cli import main
sys.exit(main(["study", "--quick", "--experiments", "2", "--trials", "10", "--workers", "1", "--out", sys.argv[1]]))
"""


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> pathlib.Path:
    """A fresh venv (no ROS, no checkout on its path) with the wheel and the locked dependencies."""
    base = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w",
                    str(base / "dist"), str(ROOT)], check=True, capture_output=True, timeout=300)
    [wheel] = (base / "dist").glob("social_foraging-*.whl")
    venv = base / "venv"
    subprocess.run([getattr(sys, "_base_executable", sys.executable), "-m", "venv", str(venv)], check=True,
                   timeout=300)
    # --no-compile: byte-compiling every dependency is half the install and tests nothing of ours.
    subprocess.run([str(venv / "bin" / "pip"), "install", "-q", "--no-compile", "-c", str(ROOT / "requirements.lock"), str(wheel)],
                   check=True, capture_output=True, timeout=600)
    return venv


def _user_env() -> dict:
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("PYTHON", "VIRTUAL_ENV", "AMENT_", "ROS_", "NUMBA_CACHE"))}
    env["PATH"] = os.defpath
    env["NUMBA_DISABLE_JIT"] = "1"
    return env


def test_the_installed_wheel_runs_the_environments_and_the_study_outside_the_checkout(installed, tmp_path):
    work = tmp_path / "user"
    work.mkdir()
    python = str(installed / "bin" / "python")
    where = subprocess.run([python, "-c", "import social_foraging; print(social_foraging.__file__)"], cwd=work,
                           env=_user_env(), capture_output=True, text=True, check=True).stdout
    assert str(installed) in where and str(ROOT) not in where
    session = subprocess.run([python, "-c", USER_SESSION, str(work / "q")], cwd=work, env=_user_env(),
                             capture_output=True, text=True, timeout=900)
    assert session.returncode == 0, session.stdout[-2000:] + session.stderr[-3000:]
    assert (work / "q" / "report.md").read_text().startswith("#")
    # Nothing was written into the installed package (caches, results) but numba's own cache.
    package = pathlib.Path(where.strip()).parent
    assert not [p for p in package.rglob("*") if p.suffix in (".npz", ".mcap", ".csv", ".md")]
    listed = subprocess.run([str(installed / "bin" / "social-foraging"), "scenarios"], cwd=work, env=_user_env(),
                            capture_output=True, text=True, timeout=120)
    assert listed.returncode == 0 and "scenario_2" in listed.stdout and "team_50" in listed.stdout
