"""scripts/reproduce_paper.py end to end with the real core, and its handling of bad input."""

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "scripts" / "reproduce_paper.py"
EXPECTED_FILES = {
    "summary.csv", "curves_scenario_1.csv", "curves_scenario_2.csv", "curves_scenario_3.csv", "complexity.csv",
    "ablation.csv", "claims.json", "report.md", "run.json", "fig6_completion_time.png",
    "fig7_min_v_convergence.png", "fig8_distinct_states.png", "ablation.png",
}


def run_script(*args, timeout=300):
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, env=env,
                          timeout=timeout, cwd=REPO)


def result_data(out: Path) -> dict[str, bytes]:
    # run.json records the run (wall time, workers); everything else is result data.
    return {p.name: p.read_bytes() for p in out.iterdir() if p.suffix in (".csv", ".json", ".md")
            and p.name != "run.json"}


@pytest.fixture(scope="module")
def quick_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("quick")
    runs = {}
    # The worker-count and seed runs need only one scenario: its seeds come from its label, not the plan.
    one_scenario = ["--scenario", "scenario_2", "--no-ablation"]
    for name, args in {"w2": ["--workers", "2"], "w1": ["--workers", "1", *one_scenario],
                       "seed": ["--workers", "1", "--seed", "1", *one_scenario]}.items():
        completed = run_script("--quick", "--out", str(base / name), *args)
        assert completed.returncode == 0, completed.stderr[-3000:]
        runs[name] = (base / name, completed)
    return runs


@pytest.mark.slow
def test_quick_study_writes_every_file_and_valid_images(quick_runs):
    out, completed = quick_runs["w2"]
    assert EXPECTED_FILES <= {p.name for p in out.iterdir()}
    for png in out.glob("*.png"):
        image = matplotlib.image.imread(png)
        assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 200
        assert image.std() > 0.01  # something is drawn
    claims = json.loads((out / "claims.json").read_text())
    assert {c["key"] for c in claims} >= {"completion_time_lower", "converges_faster", "fewer_distinct_states",
                                          "reduction_within_bounds", "state_abstraction", "paper_numbers"}
    run = json.loads((out / "run.json").read_text())
    assert run["config"]["experiments"] == 3 and run["config"]["trials"] == 40 and run["wall_time_s"] > 0
    assert "holds" in (out / "report.md").read_text()
    assert "study" in completed.stderr  # the progress bar
    summary = (out / "summary.csv").read_text().splitlines()
    # header, main conditions, the same under the other exploration reading, ablation conditions
    assert len(summary) == 1 + 3 * 2 + 3 * 2 + 6
    assert sum(",social@epsilon_both," in line or ",non_social@epsilon_both," in line for line in summary) == 6
    report = (out / "report.md").read_text()
    readings = report[report.index("## Readings"):report.index("## Results")]
    # Every claim x scenario under both explorations; the two counted claims under all three counts.
    assert readings.count("| scenario_") == 3 * 2 * (2 + 2 * 3)
    assert "paper_table_1, robot_table_state_actions (default)" in readings
    for reading in ("paper_table_1", "epsilon_both"):
        for kind in ("fig6_completion_time", "fig7_min_v_convergence", "fig8_distinct_states"):
            assert (out / f"{kind}_{reading}.png").is_file()


def scenario_rows(summary: bytes, scenario: str) -> list[str]:
    """summary.csv's rows of one scenario."""
    return [line for line in summary.decode().splitlines() if line.startswith(scenario + ",")]


@pytest.mark.slow
def test_same_seed_gives_the_same_bytes_whatever_the_workers(quick_runs):
    one, two, other = (result_data(quick_runs[name][0]) for name in ("w1", "w2", "seed"))
    assert "curves_scenario_1.csv" not in one and len(two) >= 8
    assert one["curves_scenario_2.csv"] == two["curves_scenario_2.csv"]
    rows = scenario_rows(one["summary.csv"], "scenario_2")
    assert len(rows) == 2 * 2 and rows == scenario_rows(two["summary.csv"], "scenario_2")
    assert one["summary.csv"] != other["summary.csv"]
    assert one["curves_scenario_2.csv"] != other["curves_scenario_2.csv"]


def _refused_address():
    # A port that was free a moment ago; nothing listens on it.
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{probe.getsockname()[1]}"


@pytest.mark.parametrize("args, needle", [
    (["--scheduler", "127.0.0.1:8786"], "--scheduler"),
    (["--scheduler", _refused_address()], "cannot reach the Dask scheduler"),
    (["--experiments", "-1"], "--experiments"),
    (["--trials", "0"], "--trials"),
    (["--workers", "two"], "--workers"),
    (["--seed", "-3"], "--seed"),
    (["--worker-timeout", "0"], "--worker-timeout"),
    (["--scenario", "scenario_9"], "scenario_9"),
    (["--scenario", "scenario_2", "--scenario", "scenario_2"], "given twice"),
    (["--bogus"], "--bogus"),
])
def test_bad_values_give_one_line_and_exit_2_and_write_nothing(tmp_path, args, needle):
    out = tmp_path / "out"
    completed = run_script("--quick", "--out", str(out), *args, timeout=60)
    assert completed.returncode == 2
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0], completed.stderr
    assert not out.exists()


def test_unwritable_out_dir_gives_one_line_and_exit_2(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("keep me")
    completed = run_script("--quick", "--out", str(blocker / "out"), timeout=60)
    assert completed.returncode == 2
    assert len(completed.stderr.strip().splitlines()) == 1 and "--out" in completed.stderr
    assert blocker.read_text() == "keep me"


def test_bad_scenario_file_is_reported_with_its_field(tmp_path):
    bad = tmp_path / "broken.yaml"
    bad.write_text((REPO / "config" / "scenarios" / "scenario_2.yaml").read_text().replace("count: 20", "count: -4"))
    completed = run_script("--quick", "--no-ablation", "--scenario", str(bad), "--out", str(tmp_path / "o"),
                           timeout=60)
    assert completed.returncode == 2
    assert len(completed.stderr.strip().splitlines()) == 1 and "broken.yaml" in completed.stderr
    assert not (tmp_path / "o").exists()
