"""The sim process: steps MuJoCo, publishes clock, odometry, scans, joint states, ground truth, world and
collisions; takes base velocity commands and timed arm trajectories.

    python -m services.sim_service --world NAME|PATH.yaml [--start X,Y,YAW] [--speed F|max] [--run-dir DIR]
                                   [--arm-task SCENE] [--movers N] [--doors] [--seed S]

With ``--arm-task`` the arm scene's obstacles are real bodies of the world (:mod:`sim.worlds.task_obstacles`):
parked until the first arm trajectory arrives, then placed where the scene puts them for the arm as it stands,
so that the arm touching one is a counted collision; their edges go out on ``sim/arm_obstacles`` for the
recording.

With ``--movers N`` N people walk through the world (:mod:`sim.worlds.movers`), with ``--doors`` a third of the
world's doorways close and open (:mod:`sim.worlds.doors`), both seeded by ``--seed``; their positions go out on
``sim/movers`` (10 Hz) and the closed doors on ``sim/doors`` (1 Hz and at every change). A touch is a collision
of its kind ("mover", "door", "world").

Sim time is the run's clock: everything is stamped with it. ``--speed 1`` keeps pace with the wall
clock, ``--speed 4`` runs four times faster, ``--speed max`` as fast as the machine allows.
"""

from __future__ import annotations

import argparse
import math
import threading
import time
from pathlib import Path

import numpy as np

from sim.errors import MovingObstacleError, WorldError
from sim.robot.lidar import Lidar
from sim.simulation import Simulation
from sim.worlds import Doors, Movers, add_doors, add_movers, resolve_world, world_spec
from sim.worlds.fleet import FLEET_SPACING, fleet_start_poses
from sim.worlds.task_obstacles import add_task_obstacles, place_task_obstacles

from .bus import BoundedQueue, BusConfig, Node, add_bus_arguments, robot_names
from .bus import messages as m
from .runinfo import write_service_metrics

__all__ = ["SimService", "main"]

#: A controller silent for this long [s of wall time] no longer holds the sim back.
CONTROLLER_SILENCE_S = 1.0
#: A pace hold not repeated for this long [s of wall time] is let go (its decider died). The decider repeats
#: it every 0.25 s; 3 s let the sim run on in bench runs while the decider was busy on a loaded machine.
PACE_SILENCE_S = 10.0
#: While the sim is held, its clock is published again this often [s of wall time].
HELD_CLOCK_S = 0.5
#: Commands waiting for the stepping thread: the newest matter, so a flood drops the oldest (and is counted).
INBOX_ITEMS = 256
INBOX_BYTES = 64 << 20


class SimService:
    """Wires a :class:`Simulation` to the bus; publication periods are in sim time."""

    def __init__(self, node: Node, sim: Simulation, world_msg: m.WorldInfo, *, chunk_s: float = 0.01,
                 clock_hz: float = 50.0, odom_hz: float = 50.0, scan_hz: float = 10.0, joints_hz: float = 50.0,
                 truth_hz: float = 10.0, world_period_s: float = 2.0, max_lag_s: float = 0.15,
                 task_obstacles: tuple = (), names: list[str] | None = None) -> None:
        self.node = node
        # the bus name of each robot of the sim's fleet (robot 0: the run's own), and its keys
        self.names = names or [node.keys.member_name]
        if len(self.names) != len(sim.robots):
            raise ValueError(f"{len(self.names)} robot name(s) for the {len(sim.robots)} robot(s) of the model")
        self.robot_keys = [node.keys.member(name) for name in self.names]
        self.task_obstacles = task_obstacles  # the arm scene's (rrtcore.arm.obstacles), bodies of sim's model
        self.task_edges: np.ndarray | None = None  # (n, 2, 3) [m] their world-frame edges once placed
        self.sim = sim
        self.world_msg = world_msg
        self.steps_per_chunk = max(1, round(chunk_s / sim.dt))
        ns = 1e9
        self.periods = {"clock": int(ns / clock_hz), "odom": int(ns / odom_hz), "scan": int(ns / scan_hz),
                        "joint_states": int(ns / joints_hz), "ground_truth": int(ns / truth_hz),
                        "world": int(world_period_s * ns), "movers": int(ns / 10.0), "doors": int(ns / 1.0)}
        self.next_due = dict.fromkeys(self.periods, 0)
        # commands arrive on Zenoh's threads; they are queued and applied by the stepping thread only, so
        # a callback never waits for the physics (a blocked callback stalls the session's receive path)
        self.inbox: BoundedQueue[m.Message] = BoundedQueue(INBOX_ITEMS, INBOX_BYTES, policy="drop-old")
        self.commands_refused = 0  # commands the physics refused (non-finite, malformed trajectory)
        self.commands_clamped = 0  # base commands over the base's limits, applied clipped
        self.running = threading.Event()
        self.stepping_wall = (0.0, 0.0)  # wall times [s] of the first and last step
        # closed-loop pacing: while a controller is talking, the sim runs at most max_lag ahead of the
        # sim time its latest command answered (a command is stamped with the odometry it reacts to)
        self.max_lag_ns = int(max_lag_s * 1e9)
        n = len(self.names)
        self.last_cmd_stamp = [0] * n  # per robot: the stamp its controller's latest command answered
        self.last_cmd_wall = [-math.inf] * n  # ... and when it came
        self.lag_waits = 0
        self.clock_sent_wall = -math.inf  # monotonic time the clock was last published
        # other deciders (the explorer) pace the sim the same way through run/pace/<service>
        self.pace_inbox: BoundedQueue[tuple[int, int, float]] = BoundedQueue(INBOX_ITEMS, 1 << 20, policy="drop-old")
        self.pace_limit: tuple[int, float] = (0, -math.inf)  # (sim ns the sim may not pass, wall time heard)
        self.released_heard = -math.inf  # the wall time heard of the last hold let go for silence
        self.collisions = 0  # contact events (a new touch), not steps in contact
        self.collisions_by_kind: dict[str, int] = {}  # world, robot, mover, door -> contact events
        self.collisions_by_robot = [0] * n
        self._doors_sent = -1  # the Doors.version last published
        self._touching: set[tuple[str, str]] = set()
        self.scan_ms: list[float] = []
        self.arm_runs: list[dict] = []  # per executed arm trajectory: duration and tracking error
        self._arm: dict | None = None  # the running trajectory's tracking record

    # -- inputs -----------------------------------------------------------------------------------
    def on_command(self, msg: m.Message, robot: int = 0) -> None:
        """Zenoh callback for base and arm commands (of the fleet's robot ``robot``): queue only."""
        size = msg.q.nbytes * 3 if isinstance(msg, m.ArmTrajectory) else 64
        if not self.inbox.put((robot, msg), size):
            self.node.note_dropped()

    def subscribe_commands(self) -> None:
        """Every robot's base and arm commands (``cmd/base``, ``cmd/arm`` under its name)."""
        for i, keys in enumerate(self.robot_keys):
            self.node.subscribe(keys.cmd_base, m.BaseCommand, lambda msg, i=i: self.on_command(msg, i))
            self.node.subscribe(keys.cmd_arm, m.ArmTrajectory, lambda msg, i=i: self.on_command(msg, i))

    def apply_commands(self) -> None:
        """Apply the queued commands (stepping thread)."""
        while (item := self.inbox.get_nowait()) is not None:
            robot, msg = item
            if isinstance(msg, m.BaseCommand):
                try:
                    clamped = self.sim.command_base(msg.vx, msg.vy, msg.wz, robot)
                except ValueError as exc:  # defence in depth: the bus checks first
                    self.commands_refused += 1
                    self.node.warn(f"refused a base command: {exc} ({self.commands_refused} refused so far)")
                    continue
                if clamped:
                    self.commands_clamped += 1
                    if self.commands_clamped == 1 or self.commands_clamped % 100 == 0:
                        self.node.warn(f"a base command ({msg.vx:g}, {msg.vy:g}, {msg.wz:g}) exceeded the base's "
                                       f"limits and was clipped ({self.commands_clamped} so far)")
                self.last_cmd_stamp[robot] = max(self.last_cmd_stamp[robot], msg.stamp_ns)
                self.last_cmd_wall[robot] = time.monotonic()
            elif isinstance(msg, m.ArmTrajectory):
                if robot != 0:
                    self.commands_refused += 1
                    self.node.warn(f"refused an arm trajectory for {self.names[robot]}: the arm task is the first "
                                   "robot's")
                    continue
                try:
                    self.sim.command_arm(msg.t, msg.q, msg.qd if msg.qd.shape == msg.q.shape else None)
                except ValueError as exc:
                    self.commands_refused += 1
                    self.node.warn(f"rejected an arm trajectory: {exc}")
                    continue
                self.node.info(f"executing an arm trajectory of {msg.t.shape[0]} samples, {float(msg.t[-1]):.2f} s")
                if self.task_obstacles and self.task_edges is None:
                    self.task_edges = place_task_obstacles(self.sim.model, self.sim.data, self.task_obstacles,
                                                           self.sim.base_pose())
                    self.node.info(f"placed the arm task's {len(self.task_obstacles)} obstacle(s) in the world")
                    self.node.publish("arm_obstacles", m.TreeEdges(segments=self.task_edges))
                self._arm = {"seq": msg.seq, "duration_s": float(msg.t[-1]), "errors": []}
                self.node.publish("arm_status", m.ArmStatus(state="executing", trajectory_seq=msg.seq,
                                                            duration_s=float(msg.t[-1])))

    def track_arm(self) -> None:
        """Record the tracking error of the running arm trajectory; report when it (and the settle) ends."""
        if self._arm is None:
            return
        err = self.sim.arm_tracking_error()
        if err is not None:
            self._arm["errors"].append(err)
        if not self.sim.arm_busy() and len(self._arm["errors"]) > 0:
            errs = np.asarray(self._arm.pop("errors"))
            run = {**self._arm, "tracking_error_max_rad": float(errs.max()),
                   "tracking_error_rms_rad": float(np.sqrt(np.mean(errs**2))),
                   "final_error_rad": float(errs[-1])}
            self.arm_runs.append(run)
            self._arm = None
            self.node.info(f"arm trajectory done: tracking error max {run['tracking_error_max_rad'] * 1e3:.2f} mrad, "
                           f"rms {run['tracking_error_rms_rad'] * 1e3:.2f} mrad")
            self.node.publish("arm_status", m.ArmStatus(
                state="done", trajectory_seq=run["seq"], duration_s=run["duration_s"],
                tracking_error_max_rad=run["tracking_error_max_rad"],
                tracking_error_rms_rad=run["tracking_error_rms_rad"], final_error_rad=run["final_error_rad"]))

    # -- outputs ----------------------------------------------------------------------------------
    def _due(self, name: str, now: int) -> bool:
        if now >= self.next_due[name]:
            self.next_due[name] = now + self.periods[name]
            return True
        return False

    def publish_due(self) -> None:
        sim, node = self.sim, self.node
        now = sim.time_ns
        node.set_sim_time(now)  # the sim owns the clock
        if self._due("clock", now):
            node.publish("clock", m.Clock(stamp_ns=now))
            self.clock_sent_wall = time.monotonic()
        odom, truth, joints = self._due("odom", now), self._due("ground_truth", now), self._due("joint_states", now)
        scan = self._due("scan", now)
        for i, keys in enumerate(self.robot_keys):
            if odom:
                x, y, yaw = sim.base_pose(i)
                vx, vy, wz = sim.base_twist(i)
                node.publish(keys.odom, m.Odometry(stamp_ns=now, x=x, y=y, yaw=yaw, vx=vx, vy=vy, wz=wz))
            if truth:
                x, y, yaw = sim.base_pose(i)
                node.publish(keys.ground_truth, m.Pose2D(stamp_ns=now, x=x, y=y, yaw=yaw))
            if joints:
                q, qd = sim.joint_state(i)
                node.publish(keys.joint_states, m.JointState(stamp_ns=now, position=q, velocity=qd))
            lid = sim.robots[i].lidar
            if scan and lid is not None:
                t0 = time.perf_counter()
                ranges = sim.scan(i)
                self.scan_ms.append((time.perf_counter() - t0) * 1e3)
                node.timing("lidar_scan", self.scan_ms[-1] / 1e3)
                lx, ly, lyaw = sim.lidar_pose(i)
                node.publish(keys.scan, m.LaserScan(stamp_ns=now, angle_min=lid.angle_min,
                                                    angle_increment=lid.angle_increment, sensor_x=lx, sensor_y=ly,
                                                    sensor_yaw=lyaw, ranges=ranges))
        if sim.movers is not None and self._due("movers", now):
            node.publish("movers", m.Points(stamp_ns=now, points=sim.movers.positions, values=sim.movers.radii))
        if sim.doors is not None and (self._due("doors", now) or sim.doors.version != self._doors_sent):
            self._doors_sent = sim.doors.version
            node.publish("doors", m.TreeEdges(stamp_ns=now, segments=sim.doors.closed_segments()))
        if self._due("world", now):
            self.world_msg.stamp_ns, self.world_msg.seq = now, 0
            node.publish("world", self.world_msg)
            if self.task_edges is not None:  # again with the world, for a late joiner
                node.publish("arm_obstacles", m.TreeEdges(segments=self.task_edges))

    def check_contacts(self) -> None:
        """Count and report every new touch: per robot, and by kind (the world, another robot, a mover, a door)."""
        contacts = self.sim.contacts()
        pairs = {(c.robot_geom, c.world_geom) for c in contacts}
        new = pairs - self._touching
        self._touching = pairs
        if not new:
            return
        self.collisions += len(new)
        first = {}  # a new touching pair's first contact point (two boxes touch at up to four)
        for c in contacts:
            first.setdefault((c.robot_geom, c.world_geom), c)
        for pair in sorted(new):
            c = first[pair]
            kind = c.kind
            self.collisions_by_kind[kind] = self.collisions_by_kind.get(kind, 0) + 1
            robots = [c.robot] if c.other < 0 else [c.robot, c.other]
            for r in robots:
                self.collisions_by_robot[r] += 1
                self.node.publish(self.robot_keys[r].collisions, m.Collision(
                    count=len(contacts), bodies=f"{c.robot_geom}-{c.world_geom}", x=c.position[0], y=c.position[1],
                    kind=kind))
            who = " and ".join(self.names[r] for r in robots)
            self.node.warn(f"collision ({kind}) of {who}: {c.robot_geom}-{c.world_geom} at ({c.position[0]:.2f}, "
                           f"{c.position[1]:.2f})")

    def controller_behind(self) -> bool:
        """Whether a robot's controller that is talking (a command within ``CONTROLLER_SILENCE_S`` of wall time)
        answered a sim time more than ``max_lag`` behind: the sim waits for it."""
        wall, now = time.monotonic(), self.sim.time_ns
        return any(wall - heard < CONTROLLER_SILENCE_S and now - stamp > self.max_lag_ns
                   for stamp, heard in zip(self.last_cmd_stamp, self.last_cmd_wall, strict=True))

    def on_pace(self, msg: m.PaceHold) -> None:
        """A decider says which sim time it has caught up with (stamp) and how far ahead the sim may run."""
        self.pace_inbox.put((msg.stamp_ns, int(msg.lead_s * 1e9), time.monotonic()), 32)

    def on_run_state(self, msg: m.RunState) -> None:
        if msg.state == "running":
            self.running.set()

    def run(self, speed: float | None, max_sim_time: float | None) -> None:
        """Step until stopped; ``speed`` None = as fast as possible. Holds still after ``max_sim_time``.
        Waits for the run to start (every service up) unless ``running`` is already set."""
        while not self.running.is_set() and not self.node.stopping.is_set():
            self.publish_due()  # the clock, pose and world at t = 0, for the others to start from
            self.next_due = dict.fromkeys(self.periods, 0)
            self.running.wait(0.5)
        if not self.node.stopping.is_set():
            self.node.info("the run is running: stepping")
        t_wall0, t_sim0 = time.monotonic(), self.sim.time
        self.stepping_wall = (t_wall0, t_wall0)
        held = False
        while not self.node.stopping.is_set():
            if max_sim_time is not None and self.sim.time >= max_sim_time:
                if not held:
                    held = True
                    self.stepping_wall = (t_wall0, time.monotonic())
                    self.next_due = dict.fromkeys(self.periods, 0)  # one last message of each, at the end time
                    self.publish_due()
                    self.node.info(f"max sim time {max_sim_time:g} s reached: holding still")
                self.node.stopping.wait(0.05)
                continue
            self.apply_commands()
            while (hold := self.pace_inbox.get_nowait()) is not None:
                stamp, lag, heard = hold
                self.pace_limit = (max(stamp + lag, self.pace_limit[0]), heard)
            ahead = self.sim.time_ns > self.pace_limit[0]
            silent = time.monotonic() - self.pace_limit[1]
            paced = ahead and silent < PACE_SILENCE_S
            if ahead and not paced and self.pace_limit[1] > self.released_heard:
                self.released_heard = self.pace_limit[1]  # once per hold let go
                self.node.warn(f"the pace hold at {self.pace_limit[0] / 1e9:.1f} s of sim time was not repeated for "
                               f"{silent:.1f} s of wall time: running on without it")
            if paced or self.controller_behind():
                self.lag_waits += 1
                if time.monotonic() - self.clock_sent_wall > HELD_CLOCK_S:
                    # a held sim still says what time it is: a decider (re)started meanwhile learns it, and its
                    # hold past that time lets the sim go on (it waited for a clock that never came, holding the
                    # sim with a hold at 0 that it repeated: a restarted explorer stalled the run for good)
                    self.node.publish("clock", m.Clock(stamp_ns=self.sim.time_ns))
                    self.clock_sent_wall = time.monotonic()
                time.sleep(0.0005)  # let the controller catch up with sim time
                continue
            self.sim.step(self.steps_per_chunk)
            self.check_contacts()
            self.track_arm()
            self.publish_due()
            self.stepping_wall = (t_wall0, time.monotonic())
            if speed is not None:
                ahead = (self.sim.time - t_sim0) / speed - (time.monotonic() - t_wall0)
                if ahead > 0:
                    time.sleep(ahead)


def world_info(world) -> m.WorldInfo:
    """The WorldInfo message of a world."""
    return m.WorldInfo(name=world.name, boxes=np.asarray(world.boxes, dtype=float))


def parse_speed(text: str) -> float | None:
    if text == "max":
        return None
    value = float(text)
    if not value > 0:
        raise ValueError(f"--speed must be > 0 or 'max', got {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.sim_service", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--world", default="default", help="world name or map_server YAML path")
    p.add_argument("--start", default="", metavar="X,Y,YAW", help="start pose (default: the world's)")
    p.add_argument("--speed", default="1", metavar="F|max", help="real-time factor, or 'max'")
    p.add_argument("--max-sim-time", type=float, default=None, help="hold still after this much sim time [s]")
    p.add_argument("--scan-hz", type=float, default=10.0, help="lidar rate [Hz of sim time] (default 10)")
    p.add_argument("--odom-hz", type=float, default=50.0, help="odometry and joint-state rate (default 50)")
    p.add_argument("--beams", type=int, default=360, help="lidar beams (default 360)")
    p.add_argument("--range", type=float, default=8.0, help="lidar range [m] (default 8)")
    p.add_argument("--noise", type=float, default=0.0, help="lidar range noise std [m] (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the lidar noise, the people and the doors")
    p.add_argument("--movers", type=int, default=0, metavar="N", help="people walking through the world (default 0)")
    p.add_argument("--doors", nargs="?", const="1", default="0", choices=("0", "1"), metavar="0|1",
                   help="a third of the world's doorways close and open (--doors or --doors 1; a launch file passes "
                        "--doors {doors})")
    p.add_argument("--run-dir", type=Path, default=None, help="write metrics/sim.json here at exit")
    p.add_argument("--arm-task", default="none", metavar="SCENE",
                   help="the arm scene whose obstacles become bodies of the world when the arm task starts "
                        "(default none)")
    p.add_argument("--robots", default="", metavar="NAME,NAME,...",
                   help="the fleet's robots, by their bus names (default: the run's robot alone); each gets its own "
                        "odometry, scan, commands and collisions under sapling/<name>/")
    p.add_argument("--starts", default="", metavar="X,Y,YAW;X,Y,YAW;...",
                   help="every robot's start pose (default: --start, or the world's, for the first robot, then free "
                        f"cells near it at least {FLEET_SPACING:g} m apart)")
    p.add_argument("--no-wait", action="store_true",
                   help="step at once instead of waiting for the supervisor's 'running' (for standalone use)")
    add_bus_arguments(p)
    args = p.parse_args(argv)
    speed = parse_speed(args.speed)
    world = resolve_world(args.world)
    start = tuple(float(v) for v in args.start.split(",")) if args.start else world.start
    try:
        names = robot_names(args.robots) if args.robots else []
    except ValueError as exc:
        p.error(f"--robots: {exc}")
    try:
        starts = fleet_start_poses(world, max(1, len(names)), start, args.starts)
    except (ValueError, WorldError) as exc:
        p.error(str(exc))
    obstacles: tuple = ()
    if args.arm_task not in ("", "none"):
        from rrtcore.arm.scene import resolve_arm_scene

        obstacles = resolve_arm_scene(args.arm_task).obstacles
    spec = world_spec(world, robots=len(starts))
    add_task_obstacles(spec, obstacles)
    mover_rng, door_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(args.seed).spawn(2))
    try:
        movers = (Movers(world, args.movers, mover_rng, robot_starts=[p[:2] for p in starts]) if args.movers
                  else None)
        doors = Doors(world, door_rng) if args.doors == "1" else None
    except MovingObstacleError as exc:  # a negative count, no room for the people, a world without doorways
        p.error(f"--movers/--doors: {exc}")
    if movers is not None:
        add_movers(spec, movers.n)
    if doors is not None:
        add_doors(spec, world)

    def lidar(model, idx):  # each robot's own, passing through its own base body (a fleet robot's shell)
        return Lidar(model, model.site(idx.lidar_site).name, n_beams=args.beams, max_range=args.range,
                     noise_std=args.noise, exclude_body=idx.base_body, rng=args.seed + idx.base_body)

    sim = Simulation(spec, lidar_factory=lidar, starts=starts, movers=movers, doors=doors)
    with Node("sim", BusConfig.from_args(args), impl="mujoco") as node:
        service = SimService(node, sim, world_info(world), task_obstacles=obstacles, scan_hz=args.scan_hz,
                             odom_hz=args.odom_hz, joints_hz=args.odom_hz, names=names or None)
        service.subscribe_commands()
        node.subscribe("run_state", m.RunState, service.on_run_state)
        node.subscribe(node.keys.of("pace", "**"), m.PaceHold, service.on_pace)
        if args.no_wait:
            service.running.set()
        node.ready()
        node.info(f"world {world.name}: {world.describe()}; "
                  + (f"start {start}" if len(starts) == 1 else
                     "robots " + ", ".join(f"{n} at {p}" for n, p in zip(service.names, starts, strict=True)))
                  + f"; speed {args.speed}")
        if movers is not None or doors is not None:
            node.info(f"{args.movers} people walking; "
                      + (f"doors {list(doors.active)} of {len(world.doors)} close and open" if doors else "no doors"))
        service.run(speed, args.max_sim_time)
        stepping = service.stepping_wall[1] - service.stepping_wall[0]
        write_service_metrics(args.run_dir, "sim", {
            "world": world.name, "sim_time_s": sim.time, "stepping_wall_time_s": stepping,
            "real_time_factor": sim.time / stepping if stepping > 0 else math.nan, "collisions": service.collisions,
            "collisions_by_kind": service.collisions_by_kind,
            "robot_robot_collisions": service.collisions_by_kind.get("robot", 0),
            "robots": [{"name": n, "start": list(p), "collisions": c} for n, p, c in
                       zip(service.names, starts, service.collisions_by_robot, strict=True)],
            "mover_collisions": service.collisions_by_kind.get("mover", 0),
            "door_collisions": service.collisions_by_kind.get("door", 0),
            "scan_ms_median": float(np.median(service.scan_ms)) if service.scan_ms else None,
            "waits_for_controller": service.lag_waits, "arm_trajectories": service.arm_runs,
            "commands_refused": service.commands_refused, "commands_clamped": service.commands_clamped,
            "commands_dropped": service.inbox.dropped})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
