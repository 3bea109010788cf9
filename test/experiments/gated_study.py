"""The study's command line with every experiment behind the test's gate (``dask_processes.gated_run_job``):
``python gated_study.py ARGS`` is ``reproduce_paper.py ARGS`` whose experiments wait for the test."""

from dask_processes import gated_run_job

from social_foraging.errors import run_cli
from social_foraging.cli.study import main

if __name__ == "__main__":
    run_cli(lambda: main(job_runner=gated_run_job), bound_stop=True, plain_refcounts=True)
