"""The `sapling` command: one entry point, one subcommand per job.

``bench`` (rrtcore benchmarks beside OMPL), ``up`` / ``status`` / ``stop`` (the runtime through the
supervisor), ``explore`` (autonomous exploration), ``swap`` (a service's implementation at runtime),
``replay`` (a recording back onto the bus), ``recover`` (a crashed run's recording), ``arm-plan``,
``worlds`` / ``scenes`` (what ships), ``keys`` / ``agent`` / ``router`` (a run across hosts).

Each command's module is imported only when that command runs (or shows its help), so that ``sapling status``
does not pay for MuJoCo, Pinocchio, SciPy and Rerun (seconds on a loaded machine).
"""

from __future__ import annotations

import argparse
import importlib
import os
import shutil
import sys
import textwrap
from dataclasses import dataclass

__all__ = ["COMMANDS", "Command", "build_parser", "entry", "main", "version"]


@dataclass(frozen=True)
class Command:
    """One subcommand: where its options and its run function live, what it is for, and one example of it."""

    module: str
    add: str
    run: str
    help: str
    description: str
    example: str  # a whole command line; a test parses every one
    cli_errors: bool = False  # its run function raises CommandError for user mistakes (printed, exit 2)


COMMANDS: dict[str, Command] = {
    "bench": Command("rrtcore.bench.cli", "add_arguments", "run",
                     "benchmark an rrtcore planner on a scene (optionally side by side with OMPL)",
                     "Run a planner over trials with seeds SEED, SEED+1, ... on a scene; print a table of success, "
                     "time to first solution, path length (raw and smoothed); optionally write JSON, a plot, a "
                     "parameter sweep, or OMPL's figures beside ours.",
                     "sapling bench --scene seed_2d --planner rrt_connect --trials 20 --plot rrt_connect.png"),
    "up": Command("services.supervisor.commands", "add_up_arguments", "run_up",
                  "start a run: every service of a launch file as its own process",
                  "Start the services of a launch file, watch and restart them, record the run, and stop everything "
                  "when the scenario ends (or on Ctrl-C).",
                  "sapling up --speed max --view", cli_errors=True),
    "explore": Command("services.supervisor.commands", "add_explore_arguments", "run_explore",
                       "explore a world autonomously (the whole stack, headless)",
                       "Run the exploration stack through the supervisor until exploration is done, the coverage "
                       "target is reached or the sim time is up; print progress and write the figures as JSON.",
                       "sapling explore --world office --until-coverage 0.9 --json explore.json", cli_errors=True),
    "status": Command("services.supervisor.commands", "add_status_arguments", "run_status",
                      "show the services of the running run",
                      "Ask the running run's supervisor for each service: state, health, pid, restarts, uptime, "
                      "implementation, message rate, rejected payloads.",
                      "sapling status --json", cli_errors=True),
    "replay": Command("services.recording.replay", "add_arguments", "run",
                      "put a recording back onto the bus (or --list its channels)",
                      "Replay the bus messages of a recording (a run directory or an MCAP file) onto the bus with "
                      "their original timing (scaled by --speed), to test a service against them.",
                      "sapling replay recordings/RUN --key scan --speed 2"),
    "swap": Command("services.supervisor.commands", "add_swap_arguments", "run_swap",
                    "replace a running service's implementation without dropping a request",
                    "Start the service again with another implementation, wait until it is ready, route new requests "
                    "to it, let the old instance answer what it has, then stop it.",
                    "sapling swap global_planner rrt_connect", cli_errors=True),
    "arm-plan": Command("rrtcore.arm.cli", "add_arguments", "run",
                        "plan a timed arm trajectory on an arm scene (p-RRT, p-RRT*, ...)",
                        "Plan the arm from start to goal around the scene's obstacles (IK, search, shortcut, "
                        "retiming, sample-by-sample check); print a summary; optionally write JSON and a plot of q, "
                        "q-dot, q-ddot.",
                        "sapling arm-plan --scene cluttered --planner p_rrt_star --plot arm.png"),
    "stop": Command("services.supervisor.commands", "add_stop_arguments", "run_stop",
                    "stop the running run",
                    "Ask the running run's supervisor to stop every service and end the run (what 'sapling up' "
                    "does on Ctrl-C), from another terminal.",
                    "sapling stop", cli_errors=True),
    "worlds": Command("services.catalog", "add_worlds_arguments", "run_worlds",
                      "list the shipped worlds (for --world)",
                      "Print each world that 'sapling up' and 'sapling explore' know by name, one line each.",
                      "sapling worlds"),
    "scenes": Command("services.catalog", "add_scenes_arguments", "run_scenes",
                      "list the shipped scenes (for bench and arm-plan --scene)",
                      "Print each planning scene 'sapling bench' and each arm scene 'sapling arm-plan' know by name, "
                      "one line each.",
                      "sapling scenes"),
    "keys": Command("services.bus.trust", "add_arguments", "run",
                    "make a run's keys for several hosts: a CA, certificates, access control",
                    "Make the trust material of a run across hosts: TLS with mutual authentication and Zenoh access "
                    "control that denies by default.",
                    "sapling keys init run-keys --hosts robot,workstation"),
    "agent": Command("services.supervisor.agent", "add_arguments", "run",
                     "run the services a supervisor places on this host (a run across hosts)",
                     "Join a run's bus and start, watch and stop the services its supervisor places on this host "
                     "(sapling up --place ROLE=HOST).",
                     "sapling agent --name ws --endpoint tls/192.168.1.10:7447 --keys run-keys", cli_errors=True),
    "router": Command("services.supervisor.zenoh_router", "add_arguments", "run",
                      "run a Zenoh router for hosts that cannot reach each other directly",
                      "A Zenoh router (TLS and the run's access control with --keys) that the run's processes "
                      "connect through.",
                      "sapling router --listen tls/0.0.0.0:7448 --keys run-keys", cli_errors=True),
    "recover": Command("services.recording.recover", "add_arguments", "run",
                       "make a crashed run's recording readable (MCAP segments, .rrd)",
                       "Close the MCAP segments a killed recorder or a full disk left without their footer, and "
                       "rewrite .rrd files that 'rerun rrd verify' refuses, keeping every message that reached the "
                       "disk.",
                       "sapling recover recordings/RUN"),
}


def version() -> str:
    """Sapling's version from the installed package's metadata; from pyproject.toml when run from a source tree
    that is not installed (both hold the one number, ``[project] version``)."""
    from importlib import metadata

    try:
        return metadata.version("sapling")
    except metadata.PackageNotFoundError:
        import tomllib
        from pathlib import Path

        pyproject = Path(__file__).resolve().parent.parent / "pyproject.toml"
        try:
            return tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]["version"] + " (not installed)"
        except (OSError, KeyError, tomllib.TOMLDecodeError):
            return "unknown (not installed)"


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of `sapling`; with ``command``, that command's options too (its module imported),
    otherwise every command's (every module imported)."""
    parser = argparse.ArgumentParser(
        prog="sapling",
        description="Sapling: RRT-family planning for a MuJoCo mobile manipulator.",
        epilog="Run 'sapling COMMAND --help' for a command's options. First try: sapling up --speed max",
    )
    parser.add_argument("--version", action="version", version=f"sapling {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    width = min(shutil.get_terminal_size().columns, 100) - 2  # as argparse wraps: the example stays one line
    for name, cmd in COMMANDS.items():
        p = sub.add_parser(name, help=cmd.help, description=textwrap.fill(cmd.description, width),
                           epilog=f"example:\n  {cmd.example}", formatter_class=argparse.RawDescriptionHelpFormatter)
        if command is None or command == name:
            module = importlib.import_module(cmd.module)
            getattr(module, cmd.add)(p)
            run = getattr(module, cmd.run)
            if cmd.cli_errors:
                run = module.handle(run)
            p.set_defaults(handler=run)
    return parser


#: Commands that run the bus stack in this process: after them the interpreter's teardown can abort while
#: the bus library's threads are still winding down ("FATAL: exception not rethrown", exit -6, seen after
#: every result was written), so the console script exits at once when they are done.
_HARD_EXIT_COMMANDS = frozenset({"up", "explore"})


def main(argv: list[str] | None = None) -> int:
    """Run one `sapling` command; returns its exit code."""
    return _run(argv)[0]


def _chosen(argv: list[str]) -> str | None:
    """The subcommand ``argv`` names (the first argument that is one), if any."""
    return next((a for a in argv if a in COMMANDS), None)


def _run(argv: list[str] | None) -> tuple[int, str | None]:
    """(exit code, the command run)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_chosen(argv) or "")
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2, None
    try:
        return int(args.handler(args)), args.command
    except KeyboardInterrupt:
        print(f"sapling {args.command}: interrupted", file=sys.stderr)
        return 130, args.command
    except Exception as exc:
        from rrtcore.errors import RRTCoreError  # only now: importing rrtcore costs SciPy

        if isinstance(exc, RRTCoreError):
            print(f"sapling {args.command}: error: {exc}", file=sys.stderr)
            return 2, args.command
        raise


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
