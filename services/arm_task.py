"""The main job's last act: drive back to the workstation (the start pose) and run an arm task there.

Used by the explorer after exploration ends (``--arm-task SCENE``). It is a small state machine stepped once
per decision cycle, so the explorer keeps pacing the sim meanwhile: ``routing`` (the base's plan to the
workstation is asked for; its reply comes on a later step), ``driving`` (the base controller follows it),
``planning``/``waiting`` (an ``rpc/arm_plan`` request with ``execute``, asked from a thread), ``moving`` (until
the sim reports the trajectory done on ``sim/arm_status``), then ``done`` or ``failed`` with a reason.
"""

from __future__ import annotations

import threading

import numpy as np

from .bus import Node, RequestError
from .bus import messages as m

__all__ = ["ArmTaskPhase"]

DRIVE_BUDGET_S = 240.0
"""[s] of sim time to reach the workstation."""
DRIVE_REPLANS = 3
"""Times a drive to the workstation that the controller reports blocked is planned again from where the base
stopped, before the task fails (the explorer re-plans a blocked goal the same way)."""
MOVE_MARGIN_S = 20.0
"""[s] of sim time beyond the trajectory's duration to wait for the sim's "done"."""


class ArmTaskPhase:
    """Drive to ``workstation`` (x, y), then plan and execute the arm ``scene`` there."""

    def __init__(self, node: Node, explorer, workstation: tuple[float, float], scene: str, seed: int = 0) -> None:
        self.node = node
        self.explorer = explorer
        self.workstation = workstation
        self.scene = scene
        self.seed = seed
        self.state = "start"
        self.deadline = 0.0
        self.replans = 0
        self.status: m.ArmStatus | None = None
        self.report: dict = {"scene": scene, "workstation": list(workstation)}
        self._lock = threading.Lock()
        self.joints: np.ndarray | None = None
        node.subscribe("arm_status", m.ArmStatus, self._on_status)
        node.subscribe("joint_states", m.JointState, self._on_joints)

    def _on_joints(self, msg: m.JointState) -> None:
        with self._lock:
            self.joints = np.asarray(msg.position, dtype=float).copy()

    def _on_status(self, msg: m.ArmStatus) -> None:
        with self._lock:
            self.status = msg

    def _ask(self, request: m.ArmPlanRequest) -> None:
        try:
            self._reply.append(self.node.request("arm_plan", request, timeout_s=120.0))
        except RequestError as exc:
            self._reply.append(str(exc))

    def _fail(self, why: str) -> str:
        self.state = "failed"
        self.report["result"] = f"failed: {why}"
        self.node.warn(f"arm task: {why}")
        return self.report["result"]

    def _route(self, now_s: float, failure: str) -> None:
        """Ask for the base's path to the workstation (the reply comes on a later step: ``routing``)."""
        self._routed: bool | None = None
        self._route_failure = failure
        self.state = "routing"
        self.explorer.plan_to(self.workstation, now_s, self.explorer.map.stamp_ns, then=self._on_routed)

    def _on_routed(self, ok: bool) -> None:
        self._routed = ok

    def step(self, now_s: float) -> str | None:
        """Advance; returns the outcome text once the task is over (None while it runs)."""
        ex = self.explorer
        ex.apply_replies()
        if self.state == "start":
            ex.goal = None
            here = ex.pose
            if here is not None and np.hypot(here[0] - self.workstation[0], here[1] - self.workstation[1]) < 0.3:
                self.state = "planning"
                return None
            self.deadline = now_s + DRIVE_BUDGET_S
            self._route(now_s, f"no path back to the workstation at ({self.workstation[0]:.2f}, "
                               f"{self.workstation[1]:.2f})")
            return None
        if self.state == "routing":  # the global planner's reply always comes (its request times out)
            if self._routed is None:
                return None
            if not self._routed:
                return self._fail(self._route_failure)
            if self.replans == 0:
                self.node.info(f"arm task: driving to the workstation at ({self.workstation[0]:.2f}, "
                               f"{self.workstation[1]:.2f})")
            self.state = "driving"
            return None
        if self.state == "driving":
            nav = ex.nav_state()
            if nav == "reached":
                self.state = "planning"
            elif nav == "blocked" and self.replans < DRIVE_REPLANS and now_s <= self.deadline:
                self.replans += 1
                self.node.info(f"arm task: the drive to the workstation was blocked "
                               f"({ex.nav_reason()}); planning again ({self.replans}/{DRIVE_REPLANS})")
                self._route(now_s, "the drive to the workstation was blocked and no new path was found")
            elif nav == "blocked" or now_s > self.deadline:
                return self._fail(f"the base did not reach the workstation ({nav})")
            return None
        if self.state == "planning":
            request = m.ArmPlanRequest(scene=self.scene, seed=self.seed, execute=True)
            with self._lock:
                if self.joints is not None:
                    request.from_q = self.joints.copy()
            # asked from a thread: the explorer's loop keeps pacing the sim while the planner works (a blocked
            # loop goes silent, and the sim then runs on without it)
            self._reply: list = []
            threading.Thread(target=self._ask, args=(request,), name="arm-plan", daemon=True).start()
            self.state = "waiting"
            return None
        if self.state == "waiting":
            if not self._reply:
                return None
            plan = self._reply[0]
            if isinstance(plan, str):
                return self._fail(f"no arm plan: {plan}")
            self.report.update({k: getattr(plan, k) for k in ("planner", "retime", "plan_time_s", "duration_s",
                                                              "min_clearance_m")})
            self.report["task_waypoints"] = len(plan.task_waypoints)
            self.seq = plan.executing_seq
            self.node.info(f"arm task: executing a {plan.duration_s:.2f} s trajectory planned by {plan.planner} "
                           f"in {plan.plan_time_s * 1e3:.0f} ms")
            total = plan.duration_s + plan.approach_duration_s
            self.report["approach"] = plan.to_dict().get("approach")
            self.state, self.deadline = "moving", now_s + total + MOVE_MARGIN_S
            return None
        if self.state == "moving":
            with self._lock:
                status = self.status
            if status is not None and status.state == "done" and status.trajectory_seq == self.seq:
                self.report.update({k: getattr(status, k) for k in ("tracking_error_max_rad", "tracking_error_rms_rad",
                                                                    "final_error_rad")})
                self.state = "done"
                self.report["result"] = "done"
                return f"done (tracking error max {status.tracking_error_max_rad * 1e3:.1f} mrad)"
            if now_s > self.deadline:
                return self._fail("the sim never reported the trajectory done")
            return None
        return self.report.get("result")
