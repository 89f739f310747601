"""The `sapling` command: one entry point, one subcommand per job.

``bench`` (rrtcore benchmarks beside OMPL), ``up`` / ``status`` / ``stop`` (the runtime through the
supervisor), ``explore`` (autonomous exploration), ``swap`` (a service's implementation at runtime) and
``replay`` (a recording back onto the bus).
"""

from __future__ import annotations

import argparse
import os
import sys

from rrtcore.arm import cli as arm_cli
from rrtcore.bench import cli as bench_cli
from rrtcore.errors import RRTCoreError

from .recording import recover as recover_cli
from .recording import replay as replay_cli
from .supervisor import commands

__all__ = ["build_parser", "entry", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of `sapling` with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="sapling",
        description="Sapling: RRT-family planning for a MuJoCo mobile manipulator.",
        epilog="Run 'sapling COMMAND --help' for a command's options.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    bench = sub.add_parser(
        "bench", help="benchmark an rrtcore planner on a scene (optionally side by side with OMPL)",
        description="Run a planner over trials with seeds SEED, SEED+1, ... on a scene; print a table of "
                    "success, time to first solution, path length (raw and smoothed); optionally write "
                    "JSON, a plot, a parameter sweep, or OMPL's figures beside ours.",
    )
    bench_cli.add_arguments(bench)
    bench.set_defaults(handler=bench_cli.run)

    up = sub.add_parser("up", help="start a run: every service of a launch file as its own process",
                        description="Start the services of a launch file, watch and restart them, record the run, "
                                    "and stop everything when the scenario ends (or on Ctrl-C).")
    commands.add_up_arguments(up)
    up.set_defaults(handler=commands.handle(commands.run_up))
    explore = sub.add_parser("explore", help="explore a world autonomously (the whole stack, headless)",
                             description="Run the exploration stack through the supervisor until exploration is "
                                         "done, the coverage target is reached or the sim time is up; print "
                                         "progress and write the figures as JSON.")
    commands.add_explore_arguments(explore)
    explore.set_defaults(handler=commands.handle(commands.run_explore))
    status = sub.add_parser("status", help="show the services of the running run")
    commands.add_status_arguments(status)
    status.set_defaults(handler=commands.handle(commands.run_status))
    replay = sub.add_parser("replay", help="put a recording back onto the bus (or --list its channels)",
                            description="Replay the bus messages of a recording (a run directory or an MCAP file) "
                                        "onto the bus with their original timing (scaled by --speed), to test a "
                                        "service against them. Example: sapling replay recordings/RUN --key scan")
    replay_cli.add_arguments(replay)
    replay.set_defaults(handler=replay_cli.run)
    swap = sub.add_parser("swap", help="replace a running service's implementation without dropping a request",
                          description="Start the service again with another implementation, wait until it is ready, "
                                      "route new requests to it, let the old instance answer what it has, then stop "
                                      "it. Example: sapling swap global_planner rrt_connect")
    commands.add_swap_arguments(swap)
    swap.set_defaults(handler=commands.handle(commands.run_swap))
    arm_plan = sub.add_parser("arm-plan", help="plan a timed arm trajectory on an arm scene (p-RRT, p-RRT*, ...)",
                              description="Plan the arm from start to goal around the scene's obstacles (IK, search, "
                                          "shortcut, retiming, sample-by-sample check); print a summary; optionally "
                                          "write JSON and a plot of q, q-dot, q-ddot.")
    arm_cli.add_arguments(arm_plan)
    arm_plan.set_defaults(handler=arm_cli.run)
    stop = sub.add_parser("stop", help="stop the running run")
    commands.add_stop_arguments(stop)
    stop.set_defaults(handler=commands.handle(commands.run_stop))
    recover = sub.add_parser("recover", help="make a crashed run's recording readable (MCAP segments, .rrd)",
                             description="Close the MCAP segments a killed recorder or a full disk left without "
                                         "their footer, and rewrite .rrd files that 'rerun rrd verify' refuses, "
                                         "keeping every message that reached the disk. "
                                         "Example: sapling recover recordings/RUN")
    recover_cli.add_arguments(recover)
    recover.set_defaults(handler=recover_cli.run)
    return parser


#: Commands that run the bus stack in this process: after them the interpreter's teardown can abort while
#: the bus library's threads are still winding down ("FATAL: exception not rethrown", exit -6, seen after
#: every result was written), so the console script exits at once when they are done.
_HARD_EXIT_COMMANDS = frozenset({"up", "explore"})


def main(argv: list[str] | None = None) -> int:
    """Run one `sapling` command; returns its exit code."""
    return _run(argv)[0]


def _run(argv: list[str] | None) -> tuple[int, str | None]:
    """(exit code, the command run)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2, None
    try:
        return int(args.handler(args)), args.command
    except RRTCoreError as exc:
        print(f"sapling {args.command}: error: {exc}", file=sys.stderr)
        return 2, args.command
    except KeyboardInterrupt:
        print(f"sapling {args.command}: interrupted", file=sys.stderr)
        return 130, args.command


def entry() -> None:
    """The `sapling` console script: :func:`main`, then for the bus-stack commands an immediate exit with
    its code once stdout and stderr are flushed (every file the command writes is closed by then)."""
    code, command = _run(None)
    if command in _HARD_EXIT_COMMANDS:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    raise SystemExit(code)


if __name__ == "__main__":
    entry()
