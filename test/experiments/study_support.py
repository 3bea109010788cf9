"""What the tests of the study's cluster and faults share: a small study with the real core (scenario 2, both
conditions, the default reading: six experiments), its result files, and the command line run as a process."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

from social_foraging.experiments.pipeline import reproduce
from social_foraging.experiments.study_config import StudyConfig

from dask_processes import GATE_ENV, REPO

CONFIG = StudyConfig(scenarios=("scenario_2",), experiments=3, trials=40, final_window=10, ablation=False,
                     readings=("paper_table_1",), workers=1, seed=5)
CONFIG_ARGS = ["--scenario", "scenario_2", "--experiments", "3", "--trials", "40", "--final-window", "10",
               "--no-ablation", "--readings", "paper_table_1", "--seed", "5"]
SCRIPT = REPO / "scripts" / "reproduce_paper.py"
GATED = Path(__file__).with_name("gated_study.py")


def result_files(out: Path) -> dict[str, bytes]:
    """Every result file of a study (run.json records the run: wall time, workers, scheduler)."""
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.suffix in (".csv", ".json", ".md")
            and p.name != "run.json"}


def local_result_files(out: Path) -> dict[str, bytes]:
    """The result files of CONFIG run uninterrupted in this process on one local worker, in ``out``."""
    reproduce(dataclasses.replace(CONFIG, out=str(out)), argv=["test"], progress=False)
    return result_files(out)


def start_study(*args: str, gate: Path | None = None, session: bool = False) -> subprocess.Popen:
    """The study's command line as a process (text stderr piped); with ``gate``, its experiments wait there;
    with ``session``, in a process group of its own, as a terminal's foreground job."""
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    if gate is not None:
        env[GATE_ENV] = str(gate)
    return subprocess.Popen([sys.executable, str(GATED if gate is not None else SCRIPT), *args], cwd=REPO, env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=session)


def final_lines(stderr: str) -> list[str]:
    """stderr's lines without the progress bar's."""
    return [line for line in stderr.replace("\r", "\n").splitlines() if line.strip() and not line.startswith("study")]


def alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):
        return False
