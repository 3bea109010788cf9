"""The study never hangs: every worker SIGKILLed, an experiment that kills its workers (Dask's KilledWorker) and
Ctrl-C each end the command with one line, what finished is saved, and ``--resume`` finishes the study byte for
byte as an uninterrupted run. The workers are real processes (local, or ``dask worker``) killed for real; every
experiment waits at the test's gate, so the test knows which worker holds which experiment when it acts."""

import os
import signal
import subprocess
import sys

import pytest
from distributed import Client

from social_foraging.experiments.study import plan_jobs

from dask_processes import GATE_ENV, REPO, dask_cluster, job_name, markers, wait_for
from study_support import CONFIG, CONFIG_ARGS, alive, final_lines, local_result_files, result_files, start_study

STOP_BOUND_S = 90.0        # the promise for a study whose workers are all gone (with --worker-timeout 5)
INTERRUPT_BOUND_S = 5.0    # the promise for Ctrl-C
JOBS = len(plan_jobs(CONFIG))


@pytest.fixture(scope="module")
def local_files(tmp_path_factory):
    return local_result_files(tmp_path_factory.mktemp("local"))


def saved(out):
    return sorted((out / "experiments").glob("*.npz")) if (out / "experiments").is_dir() else []


def held(gate, count):
    """The (pid, job) of ``count`` distinct jobs waiting behind the gate, once there are that many."""
    return wait_for(lambda: len(markers(gate)) >= count and markers(gate), f"{count} jobs at the gate")


def open_jobs(gate, names):
    for name in names:
        (gate / f"open_{name}").touch()


def let_two_finish_then_hold_two(gate, out):
    """Let the first two jobs through, wait until both are saved, then until two more are held; their
    (pid, job)."""
    first = held(gate, 2)
    open_jobs(gate, [job for _, job in first])
    wait_for(lambda: len(saved(out)) == 2, "two saved experiments")
    return [(pid, job) for pid, job in held(gate, 4) if job not in {job for _, job in first}]


def stopped_line(process, bound):
    """The one line (besides the progress bar) a stopped study printed, and its exit code."""
    _, stderr = process.communicate(timeout=bound)
    lines = final_lines(stderr)
    assert "Traceback" not in stderr and len(lines) == 1, stderr[-3000:]
    return process.returncode, lines[0]


def resume_locally(out, gate, local_files, saved_before):
    """``--resume`` on local workers, with the stopped run's job runner (the experiments are saved under it)
    and its gate open; the result files are the uninterrupted run's."""
    (gate / "open").touch()
    study = start_study(*CONFIG_ARGS, "--out", str(out), "--resume", "--workers", "2", gate=gate)
    _, stderr = study.communicate(timeout=300)
    assert study.returncode == 0, stderr[-3000:]
    assert f"resuming: {saved_before} of {JOBS} experiments saved in {out / 'experiments'}\n" in stderr
    assert f"{JOBS}/{JOBS}" in stderr
    assert result_files(out) == local_files
    assert not (out / "experiments").exists()  # the report holds them now


@pytest.mark.slow
def test_local_workers_all_killed_stop_the_study_and_resume_finishes_it(tmp_path, local_files):
    gate, out = tmp_path / "gate", tmp_path / "out"
    gate.mkdir()
    study = start_study(*CONFIG_ARGS, "--workers", "2", "--out", str(out), gate=gate)
    try:
        workers = {pid for pid, _ in let_two_finish_then_hold_two(gate, out)}
        assert len(workers) == 2
        for pid in workers:
            os.kill(pid, signal.SIGKILL)
        code, line = stopped_line(study, STOP_BOUND_S)
    finally:
        study.kill()
        study.wait()
    assert code == 1
    assert line.startswith("error: all 2 local workers died (the last by signal SIGKILL, running scenario_2 ")
    assert f"2 of {JOBS} experiments finished, saved in {out / 'experiments'}" in line, line
    assert len(saved(out)) == 2 and not (out / "report.md").exists()
    resume_locally(out, gate, local_files, 2)


def task_states(client):
    return client.run_on_scheduler(lambda dask_scheduler: [ts.state for ts in dask_scheduler.tasks.values()])


@pytest.mark.slow
def test_dask_workers_all_killed_stop_the_study_after_the_timeout_and_resume_finishes_it(tmp_path, local_files):
    gate, out = tmp_path / "gate", tmp_path / "out"
    gate.mkdir()
    with (dask_cluster(tmp_path, workers=2, env={GATE_ENV: str(gate)}) as cluster,
          Client(cluster.address, set_as_default=False) as probe):
        study = start_study(*CONFIG_ARGS, "--scheduler", cluster.address, "--worker-timeout", "5",
                            "--out", str(out), gate=gate)
        try:
            held_now = let_two_finish_then_hold_two(gate, out)
            # One more experiment finishes while the study is stopped, so its result dies with the workers
            # before the study has fetched it: the scheduler would compute it again, on no worker.
            study.send_signal(signal.SIGSTOP)
            open_jobs(gate, [held_now[0][1]])
            wait_for(lambda: "memory" in task_states(probe), "a result the study has not fetched")
            for worker in cluster.workers:
                os.kill(worker.pid, signal.SIGKILL)
            wait_for(lambda: not probe.nthreads(), "the scheduler to see no worker")
            study.send_signal(signal.SIGCONT)
            code, line = stopped_line(study, STOP_BOUND_S)
        finally:
            study.send_signal(signal.SIGCONT)
            study.kill()
            study.wait()
    assert code == 1
    assert line.startswith(f"error: the Dask cluster at {cluster.address} has had no worker for 5 s; "), line
    assert f"2 of {JOBS} experiments finished, saved in {out / 'experiments'}" in line, line
    resume_locally(out, gate, local_files, 2)


@pytest.mark.slow
def test_an_experiment_that_kills_its_workers_is_named_and_the_rest_is_saved(tmp_path, local_files):
    gate, out = tmp_path / "gate", tmp_path / "out"
    gate.mkdir()
    # One death is enough for KilledWorker here (allowed-failures 0), and a worker holds one task at a time,
    # so the victim's death touches the experiment it runs only.
    env = {GATE_ENV: str(gate), "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0",
           "DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION": "1.0"}
    with dask_cluster(tmp_path, workers=2, env=env) as cluster:
        victim = cluster.workers[0]
        study = start_study(*CONFIG_ARGS, "--scheduler", cluster.address, "--out", str(out), gate=gate)
        try:
            doomed = wait_for(lambda: [job for pid, job in markers(gate) if pid == victim.pid],
                              "a job on the victim")[0]
            open_jobs(gate, [job_name(job) for job in plan_jobs(CONFIG) if job_name(job) != doomed])
            wait_for(lambda: len(saved(out)) == JOBS - 1, "every other experiment saved")
            os.kill(victim.pid, signal.SIGKILL)
            code, line = stopped_line(study, STOP_BOUND_S)
        finally:
            study.kill()
            study.wait()
    job = next(job for job in plan_jobs(CONFIG) if job_name(job) == doomed)
    assert code == 1
    assert line.startswith(f"error: {job.scenario} {job.condition} experiment {job.experiment} was running on each "
                           "of 1 Dask workers that died (KilledWorker); "), line
    assert f"{JOBS - 1} of {JOBS} experiments finished" in line, line
    resume_locally(out, gate, local_files, JOBS - 1)


@pytest.mark.slow
def test_a_killed_scheduler_stops_the_study_with_one_line(tmp_path):
    gate, out = tmp_path / "gate", tmp_path / "out"
    gate.mkdir()
    with dask_cluster(tmp_path, workers=2, env={GATE_ENV: str(gate)}) as cluster:
        study = start_study(*CONFIG_ARGS, "--scheduler", cluster.address, "--out", str(out), gate=gate)
        try:
            held(gate, 2)
            os.kill(cluster.scheduler.pid, signal.SIGKILL)
            code, line = stopped_line(study, STOP_BOUND_S)
        finally:
            (gate / "open").touch()
            study.kill()
            study.wait()
    assert code == 1
    assert line.startswith("error: the Dask cluster dropped scenario_2 ") and "(scheduler-connection-lost)" in line
    assert f"0 of {JOBS} experiments finished, saved in {out / 'experiments'}" in line, line


def interrupt(study, gate):
    """Ctrl-C as a terminal sends it (to the study's whole process group) while two experiments run; the
    study's exit code and its one line, which must come within the promise."""
    held(gate, 2)
    os.killpg(study.pid, signal.SIGINT)
    try:
        return stopped_line(study, INTERRUPT_BOUND_S)
    except subprocess.TimeoutExpired:
        study.kill()
        study.wait()
        raise AssertionError(f"the study was still running {INTERRUPT_BOUND_S} s after Ctrl-C") from None


@pytest.mark.slow
def test_ctrl_c_ends_a_local_study_and_its_workers_within_5_s(tmp_path):
    gate, out = tmp_path / "gate", tmp_path / "out"
    gate.mkdir()
    study = start_study(*CONFIG_ARGS, "--workers", "2", "--out", str(out), gate=gate, session=True)
    try:
        code, line = interrupt(study, gate)
    finally:
        (gate / "open").touch()
        study.kill()
        study.wait()
    assert code == 130
    assert line == (f"interrupted: 0 of {JOBS} experiments finished, saved in {out / 'experiments'}; "
                    f"rerun with --resume to run the other {JOBS}")
    workers = {pid for pid, _ in markers(gate)}
    assert len(workers) == 2
    wait_for(lambda: not any(alive(pid) for pid in workers), "the workers to be gone", timeout=INTERRUPT_BOUND_S)


@pytest.mark.slow
def test_ctrl_c_ends_a_dask_study_within_5_s_and_cancels_its_experiments(tmp_path):
    gate, out = tmp_path / "gate", tmp_path / "out"
    gate.mkdir()
    with dask_cluster(tmp_path, workers=2, env={GATE_ENV: str(gate)}) as cluster:
        study = start_study(*CONFIG_ARGS, "--scheduler", cluster.address, "--out", str(out), gate=gate, session=True)
        try:
            code, line = interrupt(study, gate)
        finally:
            study.kill()
            study.wait()
        with Client(cluster.address, set_as_default=False) as client:
            wait_for(lambda: client.run_on_scheduler(lambda dask_scheduler: not dask_scheduler.tasks),
                     "the scheduler to drop the study's tasks")
        (gate / "open").touch()
    assert code == 130
    assert line.startswith(f"interrupted: 0 of {JOBS} experiments finished"), line


# run_cli as scripts/reproduce_paper.py calls it, around a main that sits in one C call holding the GIL (deque
# consuming 10^13 items of itertools.repeat: no bytecode runs and no signal is checked until it returns).
STUCK = """
import collections, itertools
from social_foraging.errors import run_cli

def stuck():
    print("ready", flush=True)
    collections.deque(itertools.repeat(None, 10**13), maxlen=0)

run_cli(stuck, bound_stop=True, plain_refcounts=True)
"""


def cpu_seconds(pid):
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def test_the_study_entry_points_ctrl_c_bound_holds_in_a_c_call_that_holds_the_gil(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    with open(tmp_path / "stderr", "w") as stderr:
        stuck = subprocess.Popen([sys.executable, "-c", STUCK], stdout=subprocess.PIPE, stderr=stderr, text=True,
                                 env=env)
    try:
        assert stuck.stdout.readline() == "ready\n"
        # Past the print only the C call spends CPU: a quarter second of it means the process is inside.
        start = cpu_seconds(stuck.pid)
        wait_for(lambda: cpu_seconds(stuck.pid) > start + 0.25, "the C call to run")
        stuck.send_signal(signal.SIGINT)
        stuck.wait(timeout=INTERRUPT_BOUND_S)
    finally:
        stuck.kill()
        stuck.wait()
        stuck.stdout.close()
    assert stuck.returncode in (-signal.SIGABRT, -signal.SIGKILL)
    assert "in stuck" in (tmp_path / "stderr").read_text()  # faulthandler's stack names where it hung
