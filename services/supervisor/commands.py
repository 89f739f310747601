"""`sapling up`, `sapling status`, `sapling stop`: the supervisor's command-line face."""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import socket
import sys
import time
from pathlib import Path

from ..bus import BusConfig, Node, RequestError
from ..bus import messages as m
from ..bus.node import DEFAULT_PACE_LEAD_S, PACE_CYCLE_S
from ..bus.session import DEFAULT_ENDPOINT, BusUnreachable
from .launch import LaunchError, load_launch, shipped_launch
from .live_view import LiveViewError, add_live_arguments, live_view
from .progress import RunProgress, run_verdict, summary_lines
from .supervisor import EXIT_RECORDING_TRUNCATED, Supervisor

__all__ = ["add_explore_arguments", "add_status_arguments", "add_stop_arguments", "add_swap_arguments",
           "add_up_arguments", "run_explore", "run_status", "run_stop", "run_swap", "run_up"]


SECURE_DEFAULT_ENDPOINT = "tls/127.0.0.1:7447"
"""The default endpoint when --keys is given (with keys every link is TLS, loopback too)."""


class CommandError(RuntimeError):
    """A user mistake on the command line (printed as one line, exit code 2)."""


def _endpoint_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--endpoint", default=DEFAULT_ENDPOINT,
                   help=f"the run's rendezvous endpoint, where the supervisor listens (default {DEFAULT_ENDPOINT}); "
                        "an address other than loopback needs --keys and a tls/HOST:PORT endpoint")
    p.add_argument("--keys", default=None, metavar="DIR",
                   help="the run's keys (sapling keys init DIR): TLS with mutual authentication and access control")
    p.add_argument("--robot", default="robot0", help="robot namespace (default robot0)")


def _hosts_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("several hosts")
    g.add_argument("--place", default="", metavar="ROLE=HOST,...",
                   help="run these services on other hosts, each through that host's agent (sapling agent --name "
                        "HOST); overrides the launch file's host fields. E.g. --place explorer=ws,global_planner=ws")
    g.add_argument("--router", default=None, metavar="ENDPOINT",
                   help="also meet at this Zenoh router (sapling router), for hosts that cannot reach each other "
                        "directly: this host's processes stay peers of each other (on --endpoint, by default "
                        f"{SECURE_DEFAULT_ENDPOINT} with --keys) and each links to the router; the other hosts' agents "
                        "join with sapling agent --router ENDPOINT, as the router's clients")
    g.add_argument("--zenoh-config", type=Path, default=None, metavar="FILE",
                   help="a Zenoh JSON5 config file the supervisor and every service start from (Sapling's own "
                        "settings go on top: mode, endpoints, scouting, TLS and access control with --keys)")


def parse_place(text: str, keys: Path | None) -> dict[str, str]:
    """``"explorer=ws,global_planner=ws"`` -> {service: host}; with keys, every host must have its agent's
    identity in them. CommandError naming the item otherwise."""
    from ..bus.keys import valid_robot_name

    out: dict[str, str] = {}
    for item in (i.strip() for i in text.split(",") if i.strip()):
        role, sep, host = (x.strip() for x in item.partition("="))
        if not sep or not valid_robot_name(role) or not valid_robot_name(host):
            raise CommandError(f"--place {item!r}: expected ROLE=HOST (letters, digits, '_' or '-'), e.g. "
                               "--place explorer=ws")
        if role in out:
            raise CommandError(f"--place names {role} twice")
        out[role] = host
    if keys is not None and out:
        from ..bus.trust import KeysError, TrustDir

        for host in sorted(set(out.values())):
            try:
                TrustDir(keys).cert(f"agent-{host}")
            except KeysError:
                raise CommandError(f"--place: the keys in {keys} have no agent for host {host!r} (hosts: "
                                   f"{', '.join(TrustDir(keys).hosts()) or 'none'}); make them with sapling keys "
                                   f"init DIR --hosts {host},... --force") from None
    return out


def _fleet_args(p: argparse.ArgumentParser, explore: bool = True) -> None:
    g = p.add_argument_group("a fleet and a changing world")
    g.add_argument("--robots", type=int, default=1, metavar="N",
                   help="explore with N robots in one world (default 1): they share one map, and the explorer "
                        "assigns their goals together; named <robot>, then the next numbers (robot0, robot1, ...)")
    g.add_argument("--starts", default=None, metavar="X,Y,YAW;X,Y,YAW;...",
                   help="every robot's start pose (default: --start or the world's for the first, then free places "
                        "near it at least 1.2 m apart)")
    if explore:
        g.add_argument("--coordination", default="fleet", choices=["fleet", "none"],
                       help="fleet (default): a frontier another robot is headed for is worth less to the others "
                            "(the utility discount of Burgard et al. 2005); none: every robot runs the assigner alone "
                            "(the uncoordinated baseline)")
    g.add_argument("--movers", type=int, default=0, metavar="N",
                   help="N people walk between random free places at walking speed (default 0)")
    g.add_argument("--doors", action="store_true", help="some doors close and open during the run")


def fleet_names(robot: str, n: int) -> list[str]:
    """The names of a fleet of ``n`` whose first robot is ``robot``: robot0 -> robot0, robot1, ...; a name
    without a number -> name, name1, name2, ..."""
    digits = len(robot) - len(robot.rstrip("0123456789"))
    if digits:
        stem, first = robot[:-digits], int(robot[-digits:])
        return [robot] + [f"{stem}{first + i}" for i in range(1, n)]
    return [robot] + [f"{robot}{i}" for i in range(1, n)]


def _fleet_values(args: argparse.Namespace, world) -> tuple[list[str], list[str], dict[str, str]]:
    """The fleet's names, each robot's start text, and the launch values of the fleet options."""
    n = getattr(args, "robots", 1)
    if not 1 <= n <= 8:
        raise CommandError(f"--robots must be 1 to 8, got {n}")
    movers = getattr(args, "movers", 0)
    if not 0 <= movers <= 50:
        raise CommandError(f"--movers must be 0 to 50, got {movers}")
    from sim.errors import WorldError
    from sim.worlds.fleet import fleet_start_poses

    names = fleet_names(args.robot, n)
    text = getattr(args, "starts", None) or ""
    first = tuple(float(v) for v in args.start.split(",")) if args.start else None
    try:  # a robot alone without --starts keeps --start (the launch file's {start})
        poses = fleet_start_poses(world, n, first, text) if n > 1 or text else []
    except (ValueError, WorldError) as exc:
        raise CommandError(f"--starts: {exc}") from None
    starts = [",".join(f"{v:g}" for v in pose) for pose in poses]
    values = {"robots": ",".join(names), "starts": ";".join(starts), "movers": str(movers),
              "doors": "1" if getattr(args, "doors", False) else "0",
              "coordination": getattr(args, "coordination", "fleet")}
    return names, starts, values


def _pace_lead_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--pace-lead", type=float, default=DEFAULT_PACE_LEAD_S, metavar="S",
                   help=f"how far [s of sim time] the sim may run past the explorer's latest decision, >= 1 (default "
                        f"{DEFAULT_PACE_LEAD_S:g}: lock-step, the world waits for each decision; 2: the robot drives "
                        f"on while the next decision and its plan are made)")


def _min_gain_arg(p: argparse.ArgumentParser) -> None:
    from rrtcore.exploration import AssignerOptions

    p.add_argument("--min-gain", type=float, default=AssignerOptions.min_gain, metavar="M2",
                   help="a frontier that opens less unknown area [m^2] is not worth a trip; when none is left for "
                        f"{AssignerOptions.done_cycles} decision cycles, exploration is done (default "
                        f"{AssignerOptions.min_gain:g}). It is in the chosen assigner's own gain measure: a "
                        f"value that measure can never reach is refused, one above {MIN_GAIN_WARN * 100:.0f}%% of "
                        "its reach is warned of")


#: ``--min-gain`` above this fraction of what the assigner's gain can count is warned of. nearest and umari
#: count within 1 m (3.14 m^2); on both shipped worlds, seeds 0-1 or 0-2, they ended at 0.974-0.981
#: coverage with --min-gain 1 (32%), at 0.945-0.978 with 1.5 (48%), and at 0.15-0.50 with 2 (64%).
MIN_GAIN_WARN = 0.4


def _check_min_gain(value: float, assigner: str) -> str:
    """``value`` for the launch file; an error when ``assigner``'s gain can never reach it, a warning above
    ``MIN_GAIN_WARN`` of that reach."""
    if not value >= 0.0:
        raise CommandError(f"--min-gain must be a number >= 0 (m^2 of unknown area), got {value:g}")
    from rrtcore.exploration import AssignerOptions

    from ..explorer import assigner_options

    opts = assigner_options(assigner, AssignerOptions.robot_radius, value, AssignerOptions.done_cycles)
    top = opts.max_gain
    reach = f"the {top:.2f} m^2 that {assigner}'s gain can count ({opts.gain_mode} gain within {opts.gain_radius:g} m)"
    if value >= top:
        raise CommandError(f"--min-gain {value:g} can never be met: it is at least {reach}, so exploration "
                           "would end at once")
    if value > MIN_GAIN_WARN * top:
        print(f"[sapling] warning: --min-gain {value:g} is {value / top:.0%} of {reach}; a frontier rarely opens "
              "that much, so exploration may end early", file=sys.stderr)
    return f"{value:g}"


def _check_pace_lead(value: float) -> str:
    if not value >= PACE_CYCLE_S:
        raise CommandError(f"--pace-lead must be >= {PACE_CYCLE_S:g} s (one decision cycle of the explorer), got "
                           f"{value:g}")
    return f"{value:g}"


def add_up_arguments(p: argparse.ArgumentParser) -> None:
    """The `sapling up` options (a contract)."""
    p.add_argument("--launch", default=None, metavar="FILE|NAME",
                   help="launch file (TOML) or a shipped one's name (default: main for --scenario explore, tour for "
                        "--scenario tour)")
    p.add_argument("--world", default="default", help="world name or map_server YAML path (default: default)")
    p.add_argument("--start", default=None, metavar="X,Y,YAW", help="start pose (default: the world's)")
    p.add_argument("--scenario", default="explore", choices=["explore", "tour"],
                   help="what the robot does: explore the world and then run the arm task at the workstation "
                        "(default), or drive the world's fixed tour")
    p.add_argument("--arm-task", default="report_task", metavar="SCENE|none",
                   help="the arm scene run at the end of an exploration (default report_task; none skips it)")
    p.add_argument("--assigner", default="revenue", choices=["revenue", "umari", "nearest"],
                   help="exploration goal choice (default revenue)")
    p.add_argument("--planner", default="rrt_star", choices=["rrt_star", "rrt_connect", "informed_rrt_star"],
                   help="the global planner's algorithm (default rrt_star)")
    p.add_argument("--speed", default="1", metavar="F|max", help="sim speed: real-time factor or 'max' (default 1)")
    _pace_lead_arg(p)
    _min_gain_arg(p)
    p.add_argument("--max-sim-time", type=float, default=600.0, metavar="S", help="end after S s of sim time")
    p.add_argument("--record", type=Path, default=None, metavar="DIR",
                   help="write the run here (default recordings/<date-time>-<scenario>)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the run")
    p.add_argument("--max-wall-time", type=float, default=None, metavar="S", help="give up after S s of wall time")
    _fleet_args(p, explore=False)
    add_live_arguments(p)
    _endpoint_args(p)
    _hosts_args(p)


def add_status_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the status as JSON")
    _endpoint_args(p)


def add_stop_arguments(p: argparse.ArgumentParser) -> None:
    _endpoint_args(p)


def add_swap_arguments(p: argparse.ArgumentParser) -> None:
    """The `sapling swap` options (a contract: ``sapling swap ROLE IMPL``)."""
    p.add_argument("role", metavar="ROLE", help="the service to swap, e.g. global_planner or arm_planner")
    p.add_argument("impl", metavar="IMPL", help="the implementation to switch to, e.g. rrt_connect")
    p.add_argument("--timeout", type=float, default=180.0, metavar="S",
                   help="give up waiting for the swap after S s (default 180)")
    _endpoint_args(p)


def check_endpoint(text: str, option: str = "--endpoint") -> tuple[str, int]:
    """(host, port) of a ``tcp/HOST:PORT`` or ``tls/HOST:PORT`` endpoint; a CommandError naming the option and
    value otherwise."""
    proto, sep, rest = text.partition("/")
    host, _, port = rest.rpartition(":")
    if not sep or proto not in ("tcp", "tls") or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise CommandError(f"{option} must be tcp/HOST:PORT (or tls/HOST:PORT with --keys) with a port 1-65535, "
                           f"e.g. tcp/127.0.0.1:7447; got {text!r}")
    return host.strip("[]"), int(port)


def check_trust(args: argparse.Namespace) -> Path | None:
    """The run's keys directory for ``args.endpoint`` and ``args.keys`` (see :func:`trust_for`); with keys and
    no --endpoint, the endpoint becomes :data:`SECURE_DEFAULT_ENDPOINT`."""
    keys = getattr(args, "keys", None)
    if keys and args.endpoint == DEFAULT_ENDPOINT:
        args.endpoint = SECURE_DEFAULT_ENDPOINT
    return trust_for(args.endpoint, keys)


def trust_for(endpoint: str, keys: str | Path | None, option: str = "--endpoint") -> Path | None:
    """The run's keys directory for ``endpoint``: none needed on loopback; anything else needs keys (and a
    tls/ endpoint with them). CommandError when that does not hold, with how to make keys."""
    from ..bus.trust import KeysError, TrustDir

    host, _ = check_endpoint(endpoint, option)
    proto = endpoint.split("/", 1)[0]
    loopback = host in ("localhost", "::1") or host.startswith("127.")
    if keys is None:
        if not loopback:
            raise CommandError(f"{option} {endpoint} is not on loopback: a run across hosts needs the run's "
                               "keys (TLS with mutual authentication and access control). Make them with 'sapling "
                               "keys init DIR --hosts NAME,...', then pass --keys DIR and "
                               f"{option} tls/{host}:PORT")
        if proto == "tls":
            raise CommandError(f"{option} {endpoint} is TLS: pass the run's keys with --keys DIR")
        return None
    if proto != "tls":
        raise CommandError(f"with --keys the endpoint is TLS: {option} tls/{host}:PORT, got {endpoint!r}")
    try:
        return TrustDir(Path(keys)).path.resolve()
    except KeysError as exc:
        raise CommandError(f"--keys {keys}: {exc}") from None


def _port_in_use(endpoint: str) -> bool:
    host, port = check_endpoint(endpoint)
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.3)
        try:
            return s.connect_ex((host, port)) == 0
        except OSError as exc:  # a host name that does not resolve
            raise CommandError(f"--endpoint {endpoint!r}: {exc.strerror or exc}") from None


def _check_speed(text: str) -> str:
    if text == "max":
        return text
    try:
        value = float(text)
    except ValueError:
        raise CommandError(f"--speed must be a positive number or 'max', got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise CommandError(f"--speed must be a positive number or 'max', got {text!r}")
    return text


def _check_start(text: str | None, world) -> str:
    """The ``--start`` pose for the launch file, checked like a world file's own start: three finite numbers,
    on the map, at least START_CLEARANCE from every obstacle."""
    if text is None:
        return ""
    parts = text.split(",")
    try:
        if len(parts) != 3:
            raise ValueError
        x, y, yaw = (float(p) for p in parts)
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            raise ValueError
    except ValueError:
        raise CommandError(f"--start must be X,Y,YAW (three finite numbers), got {text!r}") from None
    from sim.worlds.constants import START_CLEARANCE
    from sim.worlds.world import tour_violations

    if tour_violations(world, [(x, y)], START_CLEARANCE):
        raise CommandError(f"--start {text}: ({x:g}, {y:g}) is off the map of {world.name} or within "
                           f"{START_CLEARANCE:g} m of an obstacle (the world's own start is "
                           f"{world.start[0]:g},{world.start[1]:g},{world.start[2]:g})")
    return text


def _start_run(args: argparse.Namespace, launch_name: str, extra: dict[str, str], label: str
               ) -> tuple[Supervisor, Path, Path]:
    """Validate the common options and build the supervisor of a run (not started)."""
    try:
        launch_path = Path(launch_name) if Path(launch_name).is_file() else shipped_launch(launch_name)
        launch = load_launch(launch_path)
    except LaunchError as exc:
        raise CommandError(str(exc)) from None
    from sim.worlds import WorldError, resolve_world

    try:
        world = resolve_world(args.world)  # a bad world is the user's mistake: say so before starting anything
    except (WorldError, OSError) as exc:
        raise CommandError(f"--world {args.world}: {exc}") from None
    if not (math.isfinite(args.max_sim_time) and args.max_sim_time > 0):
        raise CommandError(f"--max-sim-time must be a positive number of seconds, got {args.max_sim_time:g}")
    if args.seed < 0:
        raise CommandError(f"--seed must be >= 0, got {args.seed}")
    if args.max_wall_time is not None and not (math.isfinite(args.max_wall_time) and args.max_wall_time > 0):
        raise CommandError(f"--max-wall-time must be a positive number of seconds, got {args.max_wall_time:g}")
    values = {"world": args.world, "start": _check_start(args.start, world), "speed": _check_speed(args.speed),
              "max_sim_time": f"{args.max_sim_time:g}", "seed": str(args.seed), "robot": args.robot, "live": "",
              **extra}
    names, starts, fleet = _fleet_values(args, world)
    values.update(fleet)
    if len(names) > 1 and not any(s.per_robot for s in launch.services):
        raise CommandError(f"--robots {len(names)}: the launch file {launch_path} has no per-robot services "
                           "(per_robot = true): it runs one robot")
    launch = launch.for_fleet(names, starts)
    keys = check_trust(args)  # before anything touches the endpoint: a remote one needs keys
    if _port_in_use(args.endpoint):
        raise CommandError(f"{args.endpoint} is in use: another run is going (stop it with 'sapling stop') or pass "
                           "--endpoint tcp/127.0.0.1:PORT")
    try:
        view = live_view(args)
    except LiveViewError as exc:
        raise CommandError(str(exc)) from None
    if view is not None:
        values["live"] = view.recorder_arg
        if view.page_url:
            print(f"[sapling] watch it live: {view.page_url}", flush=True)
    run_dir = (args.record or Path("recordings") / f"{time.strftime('%Y%m%d-%H%M%S')}-{label}").resolve()
    _check_writable(run_dir, "--record" if args.record else "the recording folder")
    values["run_dir"] = str(run_dir)
    connect: tuple[str, ...] = ()
    if args.router:  # this host's processes: peers among themselves, each also linked to the router
        trust_for(args.router, keys, "--router")
        connect = (args.router,)
    zenoh_config = getattr(args, "zenoh_config", None)
    if zenoh_config is not None and not zenoh_config.is_file():
        raise CommandError(f"--zenoh-config {zenoh_config}: no such file")
    bus = BusConfig(robot=args.robot, listen=(args.endpoint,), connect=connect, keys=keys,
                    config_file=zenoh_config.resolve() if zenoh_config else None)
    placement = parse_place(args.place, keys)
    print(f"[sapling] run {launch.name} ({launch_path}) -> {run_dir}", flush=True)
    try:
        sup = Supervisor(launch, run_dir, bus, values, placement=placement)
    except LaunchError as exc:
        raise CommandError(str(exc)) from None
    return sup, run_dir, launch_path


def _check_writable(run_dir: Path, what: str) -> None:
    """Refuse a recording folder that cannot be created or written, before anything starts."""
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        probe = run_dir / f".sapling-write-test-{os.getpid()}"
        probe.write_bytes(b"x" * 4096)
        probe.unlink()
    except OSError as exc:
        raise CommandError(f"{what} {run_dir} is not writable: {exc.strerror or exc}") from None
    free = shutil.disk_usage(run_dir).free
    if free < 4 << 20:
        print(f"[sapling] warning: only {free // 1024} KiB free in {run_dir}: the recording will stop early "
              "(the run goes on)", file=sys.stderr)


def _print_outputs(run_dir: Path) -> None:
    segments = sorted(run_dir.glob("run-*.mcap"))
    if segments:
        print(f"[sapling] MCAP: {len(segments)} segment(s) {segments[0].name}...{segments[-1].name} in {run_dir}")
    for name in ("run.rrd", "metrics.json", "map.yaml"):
        if (run_dir / name).exists():
            print(f"[sapling] {name}: {run_dir / name}")
    print(f"[sapling] logs: {run_dir / 'logs'}")
    if (run_dir / "run.rrd").exists():
        print(f"[sapling] open the recording: rerun {run_dir / 'run.rrd'}")


def run_up(args: argparse.Namespace) -> int:
    """Start the run of a launch file and watch it to the end."""
    launch = args.launch or ("main" if args.scenario == "explore" else "tour")
    extra = {"scenario": args.scenario, "arm_task": args.arm_task, "assigner": args.assigner, "planner": args.planner,
             "until_coverage": "1", "pace_lead": _check_pace_lead(args.pace_lead),
             "min_gain": _check_min_gain(args.min_gain, args.assigner)}
    sup, run_dir, _ = _start_run(args, launch, extra, args.scenario)
    return _watch(sup, run_dir, args, echo_log=False)


def _watch(sup: Supervisor, run_dir: Path, args: argparse.Namespace, *, echo_log: bool) -> int:
    """Run to the end with the progress line, then the summary; the exit code says whether the scenario did
    what it was for (1: it failed, the summary says why; 3: it did, but the recording was truncated)."""
    progress = RunProgress(args.robot, args.endpoint, echo_log=echo_log, keys=sup.bus.keys).start()
    try:
        code = sup.run(max_wall_s=args.max_wall_time)
    finally:
        progress.stop()
    print("[sapling] summary:")
    for line in summary_lines(run_dir):
        print(line)
    ok, why = run_verdict(run_dir)
    if code in (0, EXIT_RECORDING_TRUNCATED) and not ok:
        print(f"[sapling] the scenario failed: {why}")
        code = 1
    elif code == 0:
        print("[sapling] the scenario succeeded")
    _print_outputs(run_dir)
    return code


def add_explore_arguments(p: argparse.ArgumentParser) -> None:
    """The `sapling explore` options (a contract)."""
    p.add_argument("--world", default="default", help="world name or map_server YAML path (default: default)")
    p.add_argument("--start", default=None, metavar="X,Y,YAW", help="start pose (default: the world's)")
    p.add_argument("--assigner", default="revenue", choices=["revenue", "umari", "nearest"],
                   help="goal choice: revenue (ours), umari (the original), nearest (explore_lite-like)")
    p.add_argument("--planner", default="rrt_star", choices=["rrt_star", "rrt_connect", "informed_rrt_star"],
                   help="the global planner's algorithm (default rrt_star)")
    p.add_argument("--until-coverage", type=float, default=1.0, metavar="F",
                   help="stop when this fraction of the reachable free space is mapped (default: until done)")
    p.add_argument("--max-sim-time", type=float, default=900.0, metavar="S", help="end after S s of sim time")
    p.add_argument("--speed", default="max", metavar="F|max", help="sim speed (default max)")
    _pace_lead_arg(p)
    _min_gain_arg(p)
    p.add_argument("--seed", type=int, default=0, help="random seed of the run")
    p.add_argument("--record", type=Path, default=None, metavar="DIR", help="write the run here")
    p.add_argument("--json", type=Path, default=None, metavar="OUT", help="write the exploration figures here")
    p.add_argument("--max-wall-time", type=float, default=None, metavar="S", help="give up after S s of wall time")
    _fleet_args(p)
    add_live_arguments(p)
    _endpoint_args(p)
    _hosts_args(p)


def _metrics(folder: Path, name: str) -> dict:
    try:
        return json.loads((folder / f"{name}.json").read_text())
    except (OSError, ValueError):
        return {}


def fleet_figures(doc: dict, metrics: Path) -> dict:
    """explore.json with the sim's and the planner's figures: ``collisions`` (every contact of every robot),
    ``robot_robot_collisions``, ``mover_collisions``, each robot's start and collisions in ``robots``, and the
    planner's repairs (``plan_repairs``, ``repair_time_median_s``, ``fresh_plan_time_median_s``)."""
    sim, planner = _metrics(metrics, "sim"), _metrics(metrics, "global_planner")
    kinds = sim.get("collisions_by_kind") or {}
    doc["collisions"] = sim.get("collisions")
    doc["robot_robot_collisions"] = kinds.get("robot", 0) if sim else None
    doc["mover_collisions"] = kinds.get("mover", 0) if sim else None
    doc["door_collisions"] = kinds.get("door", 0) if sim else None
    by_name = {r.get("name"): r for r in sim.get("robots") or []}
    for robot in doc.get("robots") or []:
        there = by_name.get(robot["name"], {})
        robot["start"] = there.get("start")
        robot["collisions"] = there.get("collisions")
    for key in ("plan_repairs", "repair_requests", "repair_failures", "repair_time_median_s",
                "fresh_plan_time_median_s"):
        doc[key] = planner.get(key)
    return doc


def run_explore(args: argparse.Namespace) -> int:
    """Explore a world headless through the supervisor, until done, covered, or out of time."""
    if not 0.0 < args.until_coverage <= 1.0:
        raise CommandError(f"--until-coverage must be in (0, 1], got {args.until_coverage}")
    extra = {"assigner": args.assigner, "planner": args.planner, "until_coverage": f"{args.until_coverage:g}",
             "pace_lead": _check_pace_lead(args.pace_lead), "min_gain": _check_min_gain(args.min_gain, args.assigner)}
    sup, run_dir, _ = _start_run(args, "explore", extra, f"explore-{args.assigner}")
    code = _watch(sup, run_dir, args, echo_log=True)
    piece = run_dir / "metrics" / "explore.json"
    if not piece.exists():
        print("[sapling] the explorer wrote no figures (see its log)", file=sys.stderr)
        return code or 1
    doc = fleet_figures(json.loads(piece.read_text()), run_dir / "metrics")
    doc["wall_time_s"] = sup.wall_time_s()  # the run's, as in metrics.json and status.json
    print(f"[sapling] {doc['done_reason']}; coverage {doc['final_coverage']:.3f} at {doc['sim_time_s']:.0f} s of sim "
          f"time; goals {doc['goals_reached']}/{doc['goals_assigned']}, plan failures {doc['plan_failures']}")
    if args.json:
        try:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(doc, indent=1))
        except OSError as exc:
            print(f"[sapling] cannot write {args.json}: {exc.strerror or exc}", file=sys.stderr)
            return code or 1
        print(f"[sapling] wrote {args.json}")
    return code


def _client(args: argparse.Namespace) -> Node:
    keys = check_trust(args)  # first: it may make the default endpoint TLS
    return Node("cli", BusConfig(robot=args.robot, listen=(), connect=(args.endpoint,), mode="client",
                                 keys=keys, identity="operator"),
                handle_signals=False, stats_period_s=3600)


def _ask(args: argparse.Namespace, name: str, request: m.Message) -> m.Message:
    if not _port_in_use(args.endpoint):
        raise CommandError(f"no run is listening on {args.endpoint} (start one with 'sapling up')")
    with _client(args) as node:
        for attempt in range(20):
            try:
                return node.request(name, request, timeout_s=2.0)
            except RequestError:
                if attempt == 19:
                    raise
                time.sleep(0.1)
    raise CommandError("unreachable")


def run_status(args: argparse.Namespace) -> int:
    """Print each service's name, state, health, pid, restarts, uptime and message rate."""
    try:
        status = _ask(args, "status", m.StatusRequest())
    except RequestError as exc:
        raise CommandError(f"the supervisor did not answer: {exc}") from None
    if args.json:
        print(json.dumps(status.to_dict(), indent=1))
        return 0
    print(f"run {status.run} in {status.run_dir}, up {status.uptime_s:.0f} s")
    if status.recording:
        print(f"recording: {status.recording}")
    if status.foreign_tokens:
        print(f"ignored {status.foreign_tokens} liveliness tokens or heartbeats from instances this run did not start")
    print(f"{'service':<16}{'host':<8}{'state':<9}{'pid':>8}{'restarts':>9}{'swaps':>6}{'uptime':>8}  {'impl':<18}"
          f"{'out msg/s':>9}{'rejected':>9}{'errors':>7}  health")
    for s in status.services:
        health = s.health or "-"
        if s.state == "stalled":
            health = s.last_reason
        print(f"{s.name:<16}{s.host or '-':<8}{s.state:<9}{s.pid or '-':>8}{s.restarts:>9}{s.swaps:>6}"
              f"{s.uptime_s:>7.0f}s  {s.impl or '-':<18}{s.rate_out_hz:>9.1f}{s.rejected:>9}{s.handler_errors:>7}  "
              f"{health}")
    return 0


def run_swap(args: argparse.Namespace) -> int:
    """Ask the running supervisor to replace a service's implementation; print what changed."""
    if not _port_in_use(args.endpoint):
        raise CommandError(f"no run is listening on {args.endpoint} (start one with 'sapling up')")
    with _client(args) as node:
        try:
            out = node.request("swap", m.SwapRequest(service=args.role, impl=args.impl), timeout_s=args.timeout)
        except RequestError as exc:
            raise CommandError(str(exc).split(": ", 1)[-1].removeprefix("supervisor failed: ")) from None
    if not out.changed:
        print(f"{args.role} already runs {args.impl} (pid {out.pid})")
    else:
        print(f"{args.role}: {out.previous} -> {out.impl} (pid {out.pid}) in {out.swap_s:.2f} s"
              + ("" if out.drained else "; the old instance was stopped with requests unanswered"))
    return 0


def run_stop(args: argparse.Namespace) -> int:
    """Ask the running supervisor to stop the run."""
    try:
        _ask(args, "stop", m.StopRequest(reason="sapling stop"))
    except RequestError as exc:
        raise CommandError(f"the supervisor did not answer: {exc}") from None
    print("stopping the run")
    return 0


def handle(func):  # pragma: no cover - thin adapter
    def wrapped(args: argparse.Namespace) -> int:
        try:
            return func(args)
        except CommandError as exc:
            print(f"sapling {args.command}: error: {exc}", file=sys.stderr)
            return 2
        except BusUnreachable as exc:
            print(f"sapling {args.command}: error: {exc}", file=sys.stderr)
            return 1
    return wrapped
