"""The arm planner process: answers ``rpc/arm_plan`` with a timed joint trajectory, and can execute it.

    python -m services.arm_planner [--planner p_rrt_star|p_rrt|rrt_connect_joint] [--retime toppra|lspb]

A request is an :class:`~services.bus.messages.ArmPlanRequest`: a shipped scene's name (``scene``) or a scene
document (``scene_json``, the ``sapling arm-plan`` scene format), optional planner and retiming, a seed,
``execute``, and ``from_q``, where the arm is now (the sim's joint state): when the scene starts from a pose,
the planner first plans a joint-space approach (``rrt_connect_joint``) from ``from_q`` to that pose, then the
task from the approach's last configuration, and executes both as one trajectory (the reply's ``approach_*``
say how long).

It plans with :func:`rrtcore.arm.pipeline.plan_arm` (IK, task-space search with whole-arm FCL checks, shortcut,
retiming, re-check of the timed trajectory) and replies with an :class:`~services.bus.messages.ArmPlanReply`
(the fields of the ``sapling arm-plan`` output), or an :class:`ErrorReply` whose reason says what was wrong
(a bad scene field, goal unreachable, goal or start in collision, budget exceeded). With ``execute`` it sends
the trajectory to the sim (``cmd/arm``), which reports the tracking error on ``sim/arm_status`` when it is
done. For the recording it publishes the task tree (``arm/tree``) and the end-effector path (``arm/path``) in
the world frame.
"""

from __future__ import annotations

import argparse
import json
import math
import threading
import time
from dataclasses import replace

import numpy as np

from sim.robot.constants import ARM_MOUNT_POS, ARM_MOUNT_YAW

from .bus import BusConfig, Node, add_bus_arguments
from .bus import messages as m

__all__ = ["ArmPlannerService", "arm_to_world", "main"]

PLANNERS = ("p_rrt_star", "p_rrt", "rrt_connect_joint")
RETIMERS = ("toppra", "lspb")


def arm_to_world(points: np.ndarray, base_pose: tuple[float, float, float]) -> np.ndarray:
    """(..., 3) points in the arm's frame {0} -> the world frame, for a base at (x, y, yaw)."""
    x, y, yaw = base_pose
    a = yaw + ARM_MOUNT_YAW
    c, s = math.cos(yaw), math.sin(yaw)
    mount = np.array([x + c * ARM_MOUNT_POS[0] - s * ARM_MOUNT_POS[1], y + s * ARM_MOUNT_POS[0] + c * ARM_MOUNT_POS[1],
                      ARM_MOUNT_POS[2]])
    rot = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(points, dtype=float) @ rot.T + mount


class ArmPlannerService:
    """Wires :func:`rrtcore.arm.pipeline.plan_arm` to the bus."""

    def __init__(self, node: Node, planner: str, retime: str) -> None:
        self.node = node
        self.planner = planner
        self.retime = retime
        self.base_pose = (0.0, 0.0, 0.0)
        self.requests = 0
        self.failures = 0
        self.lock = threading.Lock()  # one plan at a time (the warm-up and the requests share caches)

    def warm_up(self) -> None:
        """Plan the default scene once in the background: the first plan of a process imports toppra and
        builds the collision lookups (1-9 s here), which the main job's arm task should not wait for."""
        from rrtcore.arm.pipeline import plan_arm
        from rrtcore.arm.scene import resolve_arm_scene

        with self.lock:
            t0 = time.perf_counter()
            try:
                plan_arm(resolve_arm_scene("report_task"), planner=self.planner, retime=self.retime, seed=0)
            except Exception as exc:  # a failed warm-up only means the first request pays the setup
                self.node.warn(f"warm-up failed: {exc!r}")
                return
            self.node.info(f"warmed up in {time.perf_counter() - t0:.1f} s")

    def on_odom(self, msg: m.Odometry) -> None:
        self.base_pose = (msg.x, msg.y, msg.yaw)

    def on_request(self, req: m.ArmPlanRequest) -> m.Message:
        with self.lock:
            return self._answer(req)

    def _answer(self, req: m.ArmPlanRequest) -> m.Message:
        from rrtcore.arm.errors import ArmError
        from rrtcore.arm.pipeline import plan_arm
        from rrtcore.arm.scene import arm_scene_from_dict, resolve_arm_scene

        self.requests += 1
        planner = req.planner or self.planner
        retime = req.retime or self.retime
        why = (f"unknown planner {planner!r}; choose one of: {', '.join(PLANNERS)}" if planner not in PLANNERS
               else f"unknown retime {retime!r}; choose one of: {', '.join(RETIMERS)}" if retime not in RETIMERS
               else "give a scene name or a scene document, not both" if req.scene and req.scene_json
               else None)
        if why:
            self.failures += 1
            return m.ErrorReply(reason=why)
        try:
            if req.scene_json:
                try:
                    doc = json.loads(req.scene_json)
                except ValueError as exc:
                    raise ArmError(f"the scene document is not JSON: {exc}") from None
                if not isinstance(doc, dict):
                    raise ArmError(f"the scene document must be a JSON object, got {type(doc).__name__}")
                scene = arm_scene_from_dict(doc, source="request")
            else:
                scene = resolve_arm_scene(req.scene or "report_task")
        except (ArmError, OSError) as exc:
            self.failures += 1
            return m.ErrorReply(reason=f"bad scene: {exc}")
        seed = req.seed
        approach = None
        if req.from_q.size and scene.start_position is not None:
            try:
                approach_scene = replace(scene, name=f"{scene.name} (approach)", start_q=tuple(req.from_q.tolist()),
                                         start_position=None, goal_position=scene.start_position,
                                         goal_rotation=scene.start_rotation)
            except (ArmError, TypeError, ValueError) as exc:
                self.failures += 1
                return m.ErrorReply(reason=f"bad request: from_q: {exc}")
            approach = plan_arm(approach_scene, planner="rrt_connect_joint", retime=retime, seed=seed)
            if not approach.success:
                self.failures += 1
                return m.ErrorReply(reason=f"no approach from the current arm configuration: {approach.error}")
            scene = replace(scene, start_q=tuple(float(v) for v in approach.trajectory.q[-1]), start_position=None)
        result = plan_arm(scene, planner=planner, retime=retime, seed=seed)
        if not result.success:
            self.failures += 1
            self.node.warn(f"arm plan for {scene.name} with {planner}/{retime} failed: {result.error}")
            return m.ErrorReply(reason=result.error)
        self.node.timing("arm_plan", result.plan_time_s)
        self.node.info(f"arm plan for {scene.name} with {planner}/{retime}: {len(result.task_waypoints)} task "
                       f"waypoints ({len(result.task_waypoints_raw)} raw), {result.duration_s:.2f} s trajectory, "
                       f"planned in {result.plan_time_s * 1e3:.0f} ms, min clearance {result.min_clearance_m:.3f} m")
        self._publish_for_recording(result)
        traj = result.trajectory
        timings = result.timings
        reply = m.ArmPlanReply(planner=result.planner, retime=result.retime, plan_time_s=result.plan_time_s,
                               duration_s=float(result.duration_s or 0.0),
                               min_clearance_m=float(result.min_clearance_m or 0.0), ik_s=timings.ik_s,
                               search_s=timings.search_s, smooth_s=timings.smooth_s, retime_s=timings.retime_s,
                               task_waypoints_raw=result.task_waypoints_raw, task_waypoints=result.task_waypoints,
                               joint_waypoints=result.joint_waypoints, t=traj.t, q=traj.q, qd=traj.qd, qdd=traj.qdd)
        t, q, qd = traj.t, traj.q, traj.qd
        if approach is not None:
            a = approach.trajectory
            t, q, qd = (np.concatenate([a.t, t[1:] + a.t[-1]]), np.vstack([a.q, q[1:]]), np.vstack([a.qd, qd[1:]]))
            reply.approach_planner = "rrt_connect_joint"
            reply.approach_plan_time_s, reply.approach_duration_s = approach.plan_time_s, float(approach.duration_s)
        if req.execute:
            msg = m.ArmTrajectory(t=t, q=q, qd=qd)
            self.node.publish("cmd_arm", msg)
            reply.executing_seq = msg.seq
        return reply

    def _publish_for_recording(self, result) -> None:
        """The task tree and the tool path of an :class:`~rrtcore.arm.pipeline.ArmPlanResult`, in the world frame."""
        if len(result.tree_edges):
            self.node.publish("arm_tree", m.TreeEdges(segments=arm_to_world(result.tree_edges, self.base_pose)))
        if len(result.ee_path):
            self.node.publish("arm_path", m.Path(points=arm_to_world(result.ee_path, self.base_pose)))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.arm_planner", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--planner", default="p_rrt_star", choices=PLANNERS, help="default planner (default p_rrt_star)")
    p.add_argument("--retime", default="toppra", choices=RETIMERS, help="default time parametrisation")
    add_bus_arguments(p)
    args = p.parse_args(argv)
    with Node("arm_planner", BusConfig.from_args(args), impl=args.planner) as node:
        service = ArmPlannerService(node, args.planner, args.retime)
        node.subscribe("odom", m.Odometry, service.on_odom)
        node.serve("arm_plan", service.on_request, workers=1)
        node.ready()
        threading.Thread(target=service.warm_up, name="warm-up", daemon=True).start()
        node.spin()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
