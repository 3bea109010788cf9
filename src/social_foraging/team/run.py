"""A team run: the plan, then world_sim, the robot processes and the recorder on a domain of their
own; wait for the trials, stop every child (SIGINT, then SIGTERM, then SIGKILL), and collect what they
reported."""

from __future__ import annotations

import json
import signal
import sys
import time
from pathlib import Path

from social_foraging.core.policy_table import PolicyTables
from social_foraging.core.scenario import Scenario
from social_foraging.atomic_write import remove_unfinished, write_text_atomic
from social_foraging.resources import bags_dir
from social_foraging.team.options import TeamOptions
from social_foraging.team.placement import (Launcher, NodeProcess, recorder_process, robot_process_groups,
                                            robot_processes, view_process, world_process)
from social_foraging.team.plan import TeamPlan, prepare_team, recorded_topics
from social_foraging.team.processes import SHM_DIR, ProcessGroup, child_env, claim_domain, remove_stale_shm_segments
from social_foraging.team.report import (TeamResult, collect, crash_description, exit_description, read_json,
                                         recording_stopped)

INTERRUPT_GRACE = 1.5        # s after Ctrl-C's SIGINT to the team's nodes before SIGTERM (SIGKILL 1 s later)
RECORDER_CLOSE_GRACE = 2.5   # s the recorder has to close its bag after Ctrl-C: all gone by 3.5 s
ROBOTS_END_GRACE = 10.0      # wall s the robots have to exit by themselves once the world has ended its run


def run_team(options: TeamOptions, say=print, launcher: Launcher | None = None,
             plan: TeamPlan | None = None) -> TeamResult:
    """Validate, train if needed, run the team's processes, collect what they report.

    ``launcher`` places each process (default: all on this host, discovery limited to it); ``plan``, when
    the caller prepared it already (to check every input before building a network, say)."""
    plan = plan or prepare_team(options, say)
    scenario, placement, policy, run_dir, team_params = (plan.scenario, plan.placement, plan.policy, plan.run_dir,
                                                         plan.team_params)
    stamp, record, scenario_path = plan.stamp, plan.record, options.scenario_file()
    domain, domain_lock = claim_domain(options.domain_id, say=say)
    result = TeamResult(scenario=scenario, domain_id=domain, run_dir=run_dir, policy_path=plan.policy_path, trained=plan.trained)
    stale = remove_stale_shm_segments()
    if stale:
        say(f"removed {stale} shared-memory segments of dead DDS processes from {SHM_DIR}")
    group = ProcessGroup(child_env(domain, launcher), run_dir, launcher)
    interrupted = {"signal": None}

    def on_signal(signum, _frame):
        interrupted["signal"] = signum

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    robot_names = [f"robot_{r.id}" for r in scenario.robots]
    robot_groups = robot_process_groups([r.id for r in scenario.robots], options.robots_per_process)
    spawned_at = time.time()
    bag = Path(options.bag) if options.bag else bags_dir() / f"{scenario.name}_seed{options.seed}_{stamp}.mcap"
    try:
        if record:
            bag.parent.mkdir(parents=True, exist_ok=True)
            _start(group, recorder_process(bag, scenario_path, recorded_topics(scenario, options.view is not None)),
                   team_params)
            say(f"recording to {bag}")
        if options.view is not None:
            # Before the world, so that its markers' publisher is there when the recorder is waited for.
            _start(group, view_process(scenario_path, options.view), team_params)
            say(f"view: open ws://localhost:{options.view} in Foxglove (Open connection)")
        warm_up_kernels(scenario, policy, placement)
        spawned_at = time.time()
        for process in robot_processes([r.id for r in scenario.robots], options.robots_per_process):
            _start(group, process, team_params)
        world = _start(group, world_process(), team_params)
        write_text_atomic(run_dir / "processes.json", json.dumps(
            {"domain_id": domain, "process_group": group.pgid,
             "pids": {name: child.pid for name, child in group.children.items()}}, indent=1))
        say(f"team of {scenario.n_robots} on ROS_DOMAIN_ID={domain} ({'lockstep' if options.lockstep else f'x{options.rtf:g}'}"
            f"), logs in {run_dir}")
        _wait_for_world(world, group, list(robot_groups), run_dir, options, interrupted, say)
        if interrupted["signal"] is not None:
            result.problems.append(f"interrupted by signal {interrupted['signal']}")
        elif world.returncode in (0, 1):
            # The world announced the end of its run: the robots end by themselves (as on other hosts).
            group.wait_for_exit(list(robot_groups), ROBOTS_END_GRACE)
    finally:
        if interrupted["signal"] is not None:      # all at once: within the 5 s promise
            group.stop_together({name: RECORDER_CLOSE_GRACE if name == "recorder" else INTERRUPT_GRACE
                                 for name in group.children})
        else:
            group.stop([n for n in group.children if n != "recorder"])
            if "recorder" in group.children:
                group.stop(["recorder"])          # last, so the bag holds everything the team did
        group.stop_all()
        for s, handler in previous.items():
            signal.signal(s, handler)
        result.exit_codes = group.codes()
        domain_lock.close()
    _record_exit_codes(run_dir, result.exit_codes, group.signalled)
    unfinished = remove_unfinished(run_dir)     # every writer is gone: a node stopped mid-write left these
    if unfinished:
        result.notes.append(f"removed {len(unfinished)} unfinished temporary files of stopped nodes from {run_dir} "
                            "(the files they would have replaced are complete)")
    for name, code in result.exit_codes.items():
        line = crash_description(name, code, run_dir, name in group.signalled)
        if line is None:
            continue
        # A child that crashes while run_team stops it is named, but what the run measured stands.
        (result.notes if name in group.signalled else result.problems).append(line)
    if record and result.exit_codes.get("recorder") not in (0, None):
        result.notes.append(recording_stopped(bag, result.exit_codes["recorder"]))
        from social_foraging.bag.repair import repair_note
        result.notes.append(repair_note(bag))      # a copy every MCAP reader opens, the original kept
    collect(result, scenario, options, placement, policy, run_dir, robot_names,
            predict=interrupted["signal"] is None)
    started = (read_json(run_dir / "world.json") or {}).get("stepping_started_at", 0.0)
    result.startup_seconds = max(0.0, started - spawned_at) if started else 0.0
    return result


def _start(group: ProcessGroup, process: NodeProcess, team_params: Path):
    """Start a node process as ``python -m social_foraging.nodes.<executable>`` (what its installed
    executable runs), with the arguments ``ros2 run`` would be given."""
    return group.start(process.name, [sys.executable, "-m", f"social_foraging.nodes.{process.executable}",
                                      *process.ros_arguments(team_params)])


def warm_up_kernels(scenario: Scenario, policy: PolicyTables, placement) -> None:
    """Compile (or load from numba's on-disk cache) the kernels the nodes call, once, here: m robot
    processes starting on a stale cache would each compile them at the same time."""
    from social_foraging.team.in_process import agents_acting_on, run_local_team
    run_local_team(scenario, placement, agents_acting_on(scenario, policy, 0), 1, max_ticks=40)


def _wait_for_world(world, group: ProcessGroup, robot_names, run_dir: Path, options: TeamOptions, interrupted,
                    say) -> None:
    """Wait for world_sim to finish its trials, with a progress bar; stop early on a signal or a crash."""
    from tqdm import tqdm
    bar = tqdm(total=options.trials, desc="trials", unit="trial", disable=not options.progress, file=sys.stderr)
    done = 0
    reported: set[str] = set()
    while world.poll() is None and interrupted["signal"] is None:
        time.sleep(0.2)
        summary = read_json(run_dir / "world.json")
        if summary is not None and len(summary["trials"]) > done:
            bar.update(len(summary["trials"]) - done)
            done = len(summary["trials"])
        for name in robot_names:
            code = group.children[name].poll()
            if code is not None and name not in reported:
                reported.add(name)
                if code != 0:        # 0: the world's run is over, and the robot ended with it
                    say(f"{name} exited with code {code}; the world stops it after its lockstep timeout")
        recorder = group.children.get("recorder")
        if recorder is not None and recorder.poll() is not None and "recorder" not in reported:
            reported.add("recorder")
            say(f"recorder exited with {exit_description(recorder.returncode)}; the team goes on unrecorded")
    bar.close()


def _record_exit_codes(run_dir: Path, codes: dict[str, int | None], stopped: set[str]) -> None:
    """Add every child's real exit status to processes.json (what the summaries of a killed child lack),
    and which children run_team had to stop (the others ended by themselves)."""
    path = run_dir / "processes.json"
    info = read_json(path)
    if info is not None:
        info["exit_codes"] = codes
        info["stopped"] = sorted(stopped)
        write_text_atomic(path, json.dumps(info, indent=1))
