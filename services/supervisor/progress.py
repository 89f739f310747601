"""What `sapling up` / `sapling explore` show while a run goes and when it ends.

While it runs: one line of progress (sim time, real-time factor, phase, coverage, goals, plan failures,
collisions), updated in place on a terminal and printed every ``PLAIN_PERIOD_S`` when the output is piped.
At the end: a summary table from the run's metrics, the scenario's verdict (and why it failed), and the
command that opens the recording.
"""

from __future__ import annotations

import json
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any, TextIO

from ..bus import BusConfig, Node
from ..bus import messages as m

__all__ = ["PLAIN_PERIOD_S", "RunProgress", "run_verdict", "summary_lines"]

PLAIN_PERIOD_S = 10.0
"""[s of wall time] between two progress lines when the output is not a terminal."""


class RunProgress:
    """Follows a run from a bus client: ``run/progress``, the clock and ``sim/collisions``; prints the line.
    ``echo_log``: also print the explorer's decisions (``log/explorer``) as they come."""

    def __init__(self, robot: str, endpoint: str, out: TextIO | None = None, *, echo_log: bool = False) -> None:
        self.robot = robot
        self.endpoint = endpoint
        self.out = out or sys.stdout
        self.tty = bool(getattr(self.out, "isatty", lambda: False)())
        self.echo_log = echo_log
        self.latest: m.Progress | None = None
        self.collisions = 0
        self.sim_ns = 0
        self._clock: tuple[float, int] | None = None  # (wall, sim ns) a few seconds back, for the RTF
        self.rtf = 0.0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._node: Node | None = None
        self._shown = False
        self._thread = threading.Thread(target=self._run, name="progress", daemon=True)

    def start(self) -> RunProgress:
        self._thread.start()
        return self

    def _endpoint_up(self) -> bool:
        host, _, port = self.endpoint.split("/", 1)[-1].rpartition(":")
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.settimeout(0.3)
            return s.connect_ex((host.strip("[]") or "127.0.0.1", int(port))) == 0

    def _run(self) -> None:
        cfg = BusConfig(robot=self.robot, listen=(), connect=(self.endpoint,), mode="client")
        while not self._endpoint_up():  # the supervisor opens the endpoint as the run starts
            if self._stop.wait(0.2):
                return
        try:
            with Node("progress", cfg, handle_signals=False, stats_period_s=3600, heartbeat_period_s=3600) as node:
                self._node = node
                node.subscribe("progress", m.Progress, self._on_progress, count=False)
                node.subscribe("clock", m.Clock, self._on_clock, count=False)
                node.subscribe("collisions", m.Collision, self._on_collision, count=False)
                if self.echo_log:
                    node.subscribe(node.keys.of("log", "explorer"), m.LogLine, self._on_log, count=False)
                last_plain = time.monotonic()
                while not self._stop.wait(0.5):
                    if self.tty:
                        self._show()
                    elif time.monotonic() - last_plain >= PLAIN_PERIOD_S:
                        last_plain = time.monotonic()
                        self._show()
        except Exception as exc:  # progress is a convenience; the run goes on without it, and says so
            print(f"[sapling] no progress lines: {exc}", file=sys.stderr)

    def _on_progress(self, msg: m.Progress) -> None:
        with self._lock:
            self.latest = msg

    def _on_clock(self, msg: m.Clock) -> None:
        now = time.monotonic()
        with self._lock:
            self.sim_ns = max(self.sim_ns, msg.stamp_ns)
            if self._clock is None or msg.stamp_ns < self._clock[1]:
                self._clock = (now, msg.stamp_ns)
            elif now - self._clock[0] >= 2.0:
                self.rtf = (msg.stamp_ns - self._clock[1]) / 1e9 / (now - self._clock[0])
                self._clock = (now, msg.stamp_ns)

    def _on_collision(self, msg: m.Collision) -> None:
        if msg.count > 0:
            with self._lock:
                self.collisions += 1

    def _on_log(self, msg: m.LogLine) -> None:
        self._print(f"[explore {msg.stamp_ns / 1e9:7.1f} s] {msg.text}")

    def line(self) -> str:
        """The progress line as it stands."""
        with self._lock:
            p, sim, rtf, hits = self.latest, self.sim_ns / 1e9, self.rtf, self.collisions
        head = f"[sapling] sim {sim:6.1f} s ({rtf:4.1f}x)"
        if p is None:
            return f"{head}  starting"
        goals = f"waypoints {p.goals_reached}/{p.goals_assigned}" if p.phase == "touring" else \
            f"goals {p.goals_reached}/{p.goals_assigned}"
        return (f"{head}  {p.phase:<9} coverage {p.coverage:5.1%}  {goals}  plan failures {p.plan_failures}  "
                f"collisions {hits}" + (f"  {p.detail}" if p.detail else ""))

    def _print(self, text: str) -> None:
        with self._lock:
            if self.tty and self._shown:
                self.out.write("\r\033[K")
            self.out.write(text + "\n")
            self._shown = False
            self.out.flush()

    def _show(self) -> None:
        text = self.line()
        with self._lock:
            if self.tty:
                width = 160
                self.out.write("\r\033[K" + text[:width])
                self._shown = True
            else:
                self.out.write(text + "\n")
            self.out.flush()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5)
        if self.tty and self._shown:
            self.out.write("\n")
            self.out.flush()


def _load(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def run_verdict(run_dir: Path) -> tuple[bool, str]:
    """(whether the scenario succeeded, why not) from the scenario's own metrics (explore.json or tour.json)."""
    for name in ("explore", "tour"):
        doc = _load(run_dir / "metrics" / f"{name}.json")
        if doc:
            return doc.get("outcome", "succeeded") == "succeeded", doc.get("failure", "")
    return True, ""


def summary_lines(run_dir: Path) -> list[str]:
    """The end-of-run table: coverage, T95, distance, plans, collisions, the arm task, restarts."""
    metrics = _load(run_dir / "metrics.json")
    explore = _load(run_dir / "metrics" / "explore.json")
    tour = _load(run_dir / "metrics" / "tour.json")
    rows: list[tuple[str, str]] = []
    if explore:
        t95 = explore.get("t95_s")
        rows += [("coverage", f"{explore.get('final_coverage', 0.0):.3f}"),
                 ("time to 95 % coverage", f"{t95:.0f} s of sim time" if t95 is not None else "not reached"),
                 ("distance", f"{explore.get('distance_m', 0.0):.1f} m"),
                 ("goals reached", f"{explore.get('goals_reached', 0)} of {explore.get('goals_assigned', 0)}"),
                 ("plan requests / failures", f"{explore.get('plan_requests', 0)} / {explore.get('plan_failures', 0)}")]
        arm = explore.get("arm_task")
        if arm:
            rows.append(("arm task", str(arm.get("result", "not run"))))
    if tour:
        rows += [("tour", f"{tour.get('waypoints_reached', 0)} of {tour.get('waypoints', 0)} waypoints"),
                 ("distance", f"{tour.get('distance_m', 0.0):.1f} m")]
    if "collisions" in metrics:
        rows.append(("collisions", str(metrics["collisions"])))
    if "sim_time_s" in metrics:
        rows.append(("sim time", f"{metrics['sim_time_s']:.0f} s ({metrics.get('real_time_factor', 0.0):.1f}x real "
                                 "time)"))
    restarted = {k: v["restarts"] for k, v in metrics.get("services", {}).items() if v.get("restarts")}
    rows.append(("restarts", ", ".join(f"{k} {v}" for k, v in restarted.items()) or "none"))
    rec = metrics.get("recording")
    if rec:
        rows.append(("recording", rec["state"] if rec["state"] != "truncated" else
                     f"truncated at sim time {rec['last_written_sim_s']:.1f} s ({rec['reason']})"))
    width = max(len(k) for k, _ in rows)
    return [f"  {k:<{width}}  {v}" for k, v in rows]
