"""``reproduce_paper.py --observability --quick``: exits 0 and writes its table (markdown, CSV) and plot."""

from __future__ import annotations

import csv
import math
import os
import signal
import time

from social_foraging.cli.study import main
from social_foraging.experiments.observability import QUICK, QUICK_SCENARIOS, settings


def test_quick_observability_study_writes_its_table_and_plot(tmp_path):
    assert main(["--observability", "--quick", "--out", str(tmp_path), "--workers", "1"]) == 0
    rows = list(csv.DictReader((tmp_path / "observability.csv").read_text(encoding="utf-8").splitlines()))
    assert len(rows) == len(QUICK_SCENARIOS) * len(settings())
    for row in rows:
        assert int(row["experiments"]) == QUICK.experiments
        social, non_social = float(row["social_completion_s"]), float(row["non_social_completion_s"])
        assert social > 0 and non_social > 0
        assert math.isclose(float(row["social_benefit_s"]), social - non_social, rel_tol=1e-9, abs_tol=1e-9)
    markdown = (tmp_path / "observability.md").read_text(encoding="utf-8")
    assert markdown.count("\n| scenario_2 |") == len(settings())
    assert (tmp_path / "observability.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _study_args(out) -> list[str]:
    return ["--observability", "--quick", "--experiments", "1", "--trials", "6", "--out", str(out), "--workers", "1"]


def test_resume_reuses_the_saved_experiments_and_writes_an_uninterrupted_runs_bytes(tmp_path, capsys):
    from social_foraging.experiments.observability import (ObservabilityStore, Sizing, plan,
                                                            run_observability_job)
    whole, resumed = tmp_path / "whole", tmp_path / "resumed"
    assert main(_study_args(whole)) == 0
    assert not (whole / "observability_experiments").exists()      # the table holds them now
    jobs = plan(Sizing(1, 6), QUICK_SCENARIOS, 0)
    store = ObservabilityStore(resumed)
    for job in jobs[:5]:
        store.save(job, run_observability_job(job))
    # A saved experiment of other settings (more trials) is never taken for this run's.
    other = plan(Sizing(1, 7), QUICK_SCENARIOS, 0)[5]
    store.save(other, run_observability_job(other))
    capsys.readouterr()
    assert main(_study_args(resumed) + ["--resume"]) == 0
    err = capsys.readouterr().err
    assert (f"resuming: 5 of {len(jobs)} experiments saved in {resumed / 'observability_experiments'}; "
            "1 saved under other settings, scenarios or code run again") in err, err
    for name in ("observability.md", "observability.csv", "observability.png"):
        assert (resumed / name).read_bytes() == (whole / name).read_bytes(), name
    assert [p.name for p in (resumed / "observability_experiments").iterdir()] == [store.path(other).name]


def test_ctrl_c_ends_the_study_with_one_line_naming_what_is_saved(tmp_path):
    from study_support import start_study
    out = tmp_path / "out"
    saved_dir = out / "observability_experiments"
    jobs = len(QUICK_SCENARIOS) * len(settings()) * 2
    study = start_study("--observability", "--quick", "--experiments", "1", "--trials", "40", "--workers", "1",
                        "--out", str(out))
    try:
        deadline = time.monotonic() + 240
        while not (saved_dir.is_dir() and any(saved_dir.glob("*.npz"))):
            assert study.poll() is None and time.monotonic() < deadline, study.communicate()
            time.sleep(0.05)
        os.kill(study.pid, signal.SIGINT)
        _, err = study.communicate(timeout=60)
    finally:
        study.kill()
        study.wait()
    lines = [line for line in err.replace("\r", "\n").splitlines() if line.strip() and not line.startswith("observability")]
    saved = len(list(saved_dir.glob("*.npz")))
    assert study.returncode == 130 and 0 < saved < jobs, err
    assert lines == [f"interrupted: {saved} of {jobs} experiments finished, saved in {saved_dir}; rerun with --resume "
                     f"to run the other {jobs - saved}"], err
