"""``social-foraging bag analyze`` (``scripts/analyze_bag.py``): a recorded team run, trial by trial."""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = """Analyse a recorded team run, trial by trial, into JSON and PNG plots.

Per trial: completion time, each robot's role timeline, action counts, conflicts avoided, aborted
actions and distance travelled (definitions: social_foraging.bag.analysis); then the recorder's loss
(messages missed and received, per topic with a miss). Writes DIR/analysis.json,
DIR/completion_times.png and, for the first and last trial, DIR/trajectories_trial_<k>.png and
DIR/roles_trial_<k>.png; DIR defaults to <BAG stem>_analysis beside the bag. A bag cut short by a
crash is read up to its last complete chunk, with a note naming the repair that makes it readable by
other MCAP readers. With --video FILE (.mp4 or .gif) it also renders trial K (--trial, default 0) in
the live view's colours and labels, at X sim seconds per video second (--speed, default 5; needs the
'view' extra). A missing or unreadable bag: one line on stderr, exit code 2."""
EXAMPLE = "social-foraging bag analyze bags/run.mcap --out /tmp/run_analysis --video /tmp/trial0.mp4"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """BAG [--out DIR] [--video FILE [--trial K] [--speed X]]."""
    parser.add_argument("bag", type=Path, help="MCAP file written by the recorder (or ros2 bag)")
    parser.add_argument("--out", type=Path, help="output directory (default <BAG stem>_analysis)")
    parser.add_argument("--video", type=Path, metavar="FILE", help="also render a trial as a video (.mp4 or .gif)")
    parser.add_argument("--trial", type=int, default=0, metavar="K", help="the trial of --video (default 0)")
    parser.add_argument("--speed", type=float, default=5.0, metavar="X",
                        help="sim seconds per second of --video (default 5)")
    parser.add_argument("--video-width", type=int, default=640, metavar="PX",
                        help="width of --video in pixels, a multiple of 16 (default 640)")


def _print_loss(loss: dict) -> None:
    topics = loss["topics"]
    received = sum(t["received"] for t in topics.values())
    missed = sum(t["missed"] for t in topics.values())
    plural = "" if len(topics) == 1 else "s"
    print(f"recorder loss ({loss['scope']}): {missed} missed, {received} received on {len(topics)} "
          f"topic{plural}")
    for name, counts in topics.items():
        if counts["missed"]:
            print(f"  {name}: {counts['missed']} missed, {counts['received']} received")


def run(args: argparse.Namespace) -> int:
    """Analyse the bag, write the report, print one line per trial."""
    from social_foraging.bag.analysis import analyze, is_analysed_topic, write_report
    from social_foraging.bag.reader import read_bag
    from social_foraging.bag.repair import cut_bag_notice
    if args.video is not None:
        from social_foraging.view.port import check_view_installed
        from social_foraging.view.video import check_video_options
        check_view_installed(option="--video")
        check_video_options(args.video, args.speed, width=args.video_width)
    contents = read_bag(args.bag, is_analysed_topic)
    analysis = analyze(contents)
    out_dir = args.out or args.bag.with_name(f"{args.bag.stem}_analysis")
    written = write_report(analysis, out_dir)
    if not analysis.complete_file:
        print(cut_bag_notice(args.bag, analysis.chunks_read, analysis.chunks_damaged))
    print(f"{'trial':>5} {'done':>4} {'completion s':>12} {'conflicts avoided':>17} {'aborted':>7} "
          f"{'distance m':>10}")
    for trial in analysis.trials:
        print(f"{trial['trial_index']:>5} {'yes' if trial['completed'] else 'NO':>4} "
              f"{trial['completion_time']:>12.2f} {trial['conflicts_avoided']:>17} "
              f"{trial['aborted_actions']:>7} {trial['distance_m']:>10.1f}")
    for trial in analysis.incomplete_trials:
        print(f"{trial['trial_index']:>5}  cut short (started at {trial['start_time']:.2f} s)")
    if analysis.loss is not None:
        _print_loss(analysis.loss)
    if args.video is not None:
        from social_foraging.view.bag_source import BagTimeline
        from social_foraging.view.video import write_video
        frames = write_video(BagTimeline(contents), args.video, args.trial, args.speed, width=args.video_width)
        written.append(args.video)
        print(f"video: trial {args.trial}, {frames} frames at x{args.speed:g}")
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python scripts/analyze_bag.py BAG [--out DIR] [--video FILE [--trial K] [--speed X]]``."""
    from social_foraging.cli import run_command
    return run_command(__name__, "analyze_bag.py", argv)
