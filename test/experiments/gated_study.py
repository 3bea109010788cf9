"""The study's command line with every experiment behind the test's gate (``dask_processes.gated_run_job``):
``python gated_study.py ARGS`` is ``reproduce_paper.py ARGS`` whose experiments wait for the test."""

import sys

from dask_processes import gated_run_job

from social_foraging.experiments.study_cli import main

if __name__ == "__main__":
    sys.exit(main(job_runner=gated_run_job))
