"""A fleet in the recording: several robots' keys recorded into one run, each robot drawn apart in its colour.

The recordings are real files read back with Rerun's own chunk reader (``rerun.chunk.RrdReader``: entity paths,
colours, positions), ``rerun rrd verify`` and the standard MCAP reader; one test runs the recorder process.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rerun.chunk import RrdReader

from services.bus import Keys, Node, wire
from services.bus import messages as m
from services.recorder import build_parser, fleet_names, namespaces
from services.recorder import main as recorder_main
from services.recording import RecordingSink, RerunWriter
from services.recording.fleet import FLEET_COLORS, FleetLayout, robot_of
from services.recording.replay import ReplayError, list_channels, parse_as_robot, replay, robot_namespaces
from services.supervisor import load_launch, shipped_launch

from .fleet_scene import ROBOTS, fleet_scene, write_scene
from .test_recorder import Recorder, Watch, rerun_cli, standard_read

FLEET = ("robot0", "robot1", "robot2")


def rows(rrd: Path) -> dict[str, list[dict[str, Any]]]:
    """Every logged row of a recording by entity path (``/map/world/...``), static rows first, read back with
    Rerun's chunk reader: {entity: [{"LineStrips2D:colors": [...], ...}, ...]}."""
    found: dict[str, list[dict[str, Any]]] = {}
    chunks = sorted(RrdReader(str(rrd)).stream(), key=lambda ch: not ch.is_static)
    for chunk in chunks:
        batch = chunk.to_record_batch()
        components = [n for n in batch.schema.names if ":" in n]  # Archetype:field; not the row ids and times
        found.setdefault(chunk.entity_path, []).extend(batch.select(components).to_pylist())
    return found


def rgb(packed: int) -> tuple[int, int, int]:
    """Rerun's packed 0xRRGGBBAA colour -> (r, g, b)."""
    return (packed >> 24) & 0xFF, (packed >> 16) & 0xFF, (packed >> 8) & 0xFF


def last(found: dict[str, list[dict[str, Any]]], entity: str, component: str) -> Any:
    """The latest value of one component of an entity (None if it was never logged)."""
    values = [r[component] for r in found.get(entity, []) if r.get(component) is not None]
    return values[-1] if values else None


def fleet_messages(run: str = "robot0", robots: tuple[str, ...] = FLEET, n_odom: int = 15
                   ) -> list[tuple[str, m.Message]]:
    """(full key, message): what a short fleet run says. Robot i drives along y = 1 + i; the run's keys (map,
    movers, doors, progress) under the run's namespace."""
    keys = Keys(run)
    grid = np.zeros((60, 100), np.int8)
    grid[[0, -1], :] = 100
    out: list[tuple[str, m.Message]] = [
        (keys.map, m.OccupancyGrid(stamp_ns=1, resolution=0.05, origin_x=0.0, origin_y=0.0, data=grid)),
        (keys.movers, m.Points(stamp_ns=5, points=np.array([[3.0, 0.5], [4.0, 2.5]]), values=np.array([0.3, 0.25]))),
        (keys.doors, m.TreeEdges(stamp_ns=5, segments=np.array([[[4.5, 0.0], [4.5, 0.9]], [[2.0, 3.0], [2.9, 3.0]]]))),
        (keys.progress, m.Progress(stamp_ns=5, coverage=0.35)),
    ]
    for i, name in enumerate(robots):
        k = keys.member(name)
        y = 1.0 + i
        for j in range(n_odom):
            t = 10_000_000 * (j + 1)
            out.append((k.odom, m.Odometry(stamp_ns=t, x=0.5 + 0.1 * j, y=y, yaw=0.0, vx=0.2)))
        t = 10_000_000 * (n_odom + 1)
        ranges = np.full(36, 1.2, np.float32)
        out += [
            (k.scan, m.LaserScan(stamp_ns=t, angle_min=-np.pi, angle_increment=2 * np.pi / 36, sensor_x=1.9,
                                 sensor_y=y, ranges=ranges)),
            (k.path, m.Path(stamp_ns=t, points=np.array([[1.9, y], [3.0, y + 0.2], [4.0, y]]))),
            (k.planned, m.Path(stamp_ns=t, points=np.array([[1.9, y], [4.0, y]]))),
            (k.goal, m.Pose2D(stamp_ns=t, x=4.0, y=y)),
            (k.of("frontiers", "local"), m.Points(stamp_ns=t, points=np.array([[4.2, y + 0.3]]),
                                                  values=np.array([0.7]))),
            (k.nav_status, m.NavStatus(stamp_ns=t, state="following", path_seq=1)),
            (k.cmd_base, m.BaseCommand(stamp_ns=t, vx=0.2)),
            (k.joint_states, m.JointState(stamp_ns=t, position=np.full(6, 0.1 * i), velocity=np.zeros(6))),
        ]
    return out


def _gate(key: str, payload: bytes, encoding: str | None, attachment: bytes | None) -> m.Message:
    return wire.decode(payload, encoding=encoding, attachment=attachment)


def record_with_sink(out: Path, items: list[tuple[str, m.Message]], robots: tuple[str, ...] | None) -> RecordingSink:
    with RecordingSink(out, _gate, robots=robots) as sink:
        for seq, (key, msg) in enumerate(items, 1):
            payload, enc = wire.encode(msg)
            sink.submit(key, payload, enc, wire.header(seq, payload))
    assert sink.counts.write_errors == 0 and sink.counts.written == len(items)
    return sink


def test_a_fleet_recording_draws_each_robot_apart_in_its_own_colour(tmp_path) -> None:
    items = fleet_messages()
    record_with_sink(tmp_path, items, FLEET)
    rrd = tmp_path / "run.rrd"
    assert rerun_cli("rrd", "verify", str(rrd)).returncode == 0
    found = rows(rrd)

    assert FLEET_COLORS[0] == (230, 120, 20)  # the one-robot orange stays the first robot's
    for i, name in enumerate(FLEET):
        mp, wd, color = f"/map/world/robots/{name}", f"/world/robots/{name}", FLEET_COLORS[i]
        for entity in (f"{mp}/robot", f"{mp}/robot/footprint", f"{mp}/robot/heading", f"{mp}/trail", f"{mp}/scan",
                       f"{mp}/nav/path", f"{mp}/nav/planned", f"{mp}/nav/goal", f"{mp}/explore/frontiers/local",
                       f"{wd}/robot", f"{wd}/robot/base", f"{wd}/scan", f"{wd}/nav/path", f"{wd}/nav/goal",
                       f"/fleet/{name}/distance_m", f"/fleet/{name}/nav_state", f"/fleet/{name}/commands/base",
                       f"/fleet/{name}/arm/q", f"/log/{name}/nav/status"):
            assert entity in found, f"{entity} missing from the fleet recording"
        for entity, comp in ((f"{mp}/robot/footprint", "LineStrips2D:colors"), (f"{mp}/trail", "LineStrips2D:colors"),
                             (f"{mp}/nav/path", "LineStrips2D:colors"), (f"{mp}/nav/goal", "Points2D:colors"),
                             (f"{mp}/explore/frontiers/local", "Points2D:colors"),
                             (f"{wd}/robot/base", "Boxes3D:colors")):
            assert {rgb(c) for c in last(found, entity, comp)} == {color}, f"{entity} is not in {name}'s colour"
        assert last(found, f"{mp}/robot/footprint", "LineStrips2D:labels") == [name]
        # each robot's own trail, path and goal: along its own line y = 1 + i
        trail = np.array(last(found, f"{mp}/trail", "LineStrips2D:strips")[0])
        np.testing.assert_allclose(trail[:, 1], 1.0 + i)
        assert trail[0, 0] == pytest.approx(0.5) and trail[-1, 0] == pytest.approx(1.9)
        np.testing.assert_allclose(last(found, f"{mp}/nav/goal", "Points2D:positions"), [[4.0, 1.0 + i]])
        assert last(found, f"/fleet/{name}/distance_m", "Scalars:scalars") == [pytest.approx(1.4)]
        assert last(found, f"/fleet/{name}/nav_state", "Scalars:scalars") == [1.0]  # following
        if "/world/robots/robot0/robot/arm" in found:
            assert f"{wd}/robot/arm" in found
    assert len({rgb(last(found, f"/map/world/robots/{n}/trail", "LineStrips2D:colors")[0]) for n in FLEET}) == 3
    # nothing of a fleet lands on the one-robot paths
    for entity in ("/map/world/robot", "/map/world/trail", "/map/world/scan", "/map/world/nav/path", "/world/robot",
                   "/commands/base", "/arm/q"):
        assert entity not in found, f"{entity} in a fleet recording"

    # movers: discs of their radii in the map, cylinders in 3D; closed doors: thick red strips and red slabs
    np.testing.assert_allclose(last(found, "/map/world/movers", "Points2D:radii"), [0.3, 0.25], rtol=1e-6)
    np.testing.assert_allclose(last(found, "/world/movers", "Cylinders3D:radii"), [0.3, 0.25], rtol=1e-6)
    assert len(last(found, "/world/movers", "Cylinders3D:centers")) == 2
    assert {rgb(c) for c in last(found, "/map/world/doors", "LineStrips2D:colors")} == {(220, 20, 20)}
    assert last(found, "/map/world/doors", "LineStrips2D:radii")[0] >= 0.05
    assert len(last(found, "/map/world/doors", "LineStrips2D:strips")) == 2
    sizes = np.array(last(found, "/world/doors", "Boxes3D:half_sizes")) * 2
    np.testing.assert_allclose(sizes[:, 0], [0.9, 0.9], rtol=1e-6)  # each slab spans its doorway
    assert last(found, "/metrics/coverage", "Scalars:scalars") == [pytest.approx(0.35)]
    assert last(found, "/metrics/coverage", "SeriesLines:names") == ["fleet coverage"]


def test_a_fleet_mcap_keeps_each_robot_on_its_own_topics(tmp_path) -> None:
    items = fleet_messages()
    record_with_sink(tmp_path, items, FLEET)
    by_topic: dict[str, list[bytes]] = {}
    for topic, _schema, data in standard_read(tmp_path / "run-000.mcap"):
        by_topic.setdefault(topic, []).append(data)
    for name in FLEET:
        assert len(by_topic[f"sapling/{name}/sim/odom"]) == 15
        for path in ("sim/scan", "nav/path", "nav/planned", "nav/goal", "explore/frontiers/local", "nav/status"):
            assert len(by_topic[f"sapling/{name}/{path}"]) == 1, f"sapling/{name}/{path}"
    for path in ("map/full", "sim/movers", "sim/doors", "run/progress"):
        assert f"sapling/robot0/{path}" in by_topic
    sent = {(k, wire.encode(msg)[0]) for k, msg in items}
    assert {(t, d) for t, ds in by_topic.items() for d in ds} == sent  # each message once, on its own key
    assert {c.topic for c in list_channels(tmp_path)} == {k for k, _ in items}


def test_a_one_robot_recording_keeps_its_paths_and_colours(tmp_path) -> None:
    """One robot (announced or not): the entity tree and the colours of before, whatever the namespace."""
    for robots, run in ((("robot0",), "robot0"), (None, "someone")):
        folder = tmp_path / run
        items = [(k, msg) for k, msg in fleet_messages(run, robots=(run,))]
        record_with_sink(folder, items, robots)
        found = rows(folder / "run.rrd")
        for entity in ("/map/world/robot", "/map/world/robot/footprint", "/map/world/trail", "/map/world/scan",
                       "/map/world/nav/path", "/map/world/nav/planned", "/map/world/nav/goal",
                       "/map/world/explore/frontiers/local", "/world/robot", "/world/robot/base", "/world/scan",
                       "/commands/base", "/arm/q", "/map/world/movers", "/map/world/doors", "/world/doors"):
            assert entity in found, f"{entity} missing from a one-robot recording"
        assert not [e for e in found if "/robots/" in e or e.startswith("/fleet")]
        assert {rgb(c) for c in last(found, "/map/world/robot/footprint", "LineStrips2D:colors")} == {(230, 120, 20)}
        assert {rgb(c) for c in last(found, "/map/world/scan", "Points2D:colors")} == {(220, 30, 30)}
        assert {rgb(c) for c in last(found, "/map/world/nav/path", "LineStrips2D:colors")} == {(20, 90, 230)}
        assert last(found, "/metrics/coverage", "SeriesLines:names") == ["coverage"]


def test_a_robot_nobody_announced_gets_the_next_colour(tmp_path) -> None:
    with RerunWriter(tmp_path / "a.rrd", run_name="t", robots=["a", "b"]) as w:
        for name in ("a", "b", "late"):
            w.record(f"sapling/{name}/sim/odom", m.Odometry(stamp_ns=1, x=1.0))
    found = rows(tmp_path / "a.rrd")
    colors = [rgb(last(found, f"/map/world/robots/{n}/robot/footprint", "LineStrips2D:colors")[0])
              for n in ("a", "b", "late")]
    assert colors == list(FLEET_COLORS[:3])
    layout = FleetLayout(["a", "b"])
    assert layout.robot("b").series_path("commands/base") == "fleet/b/commands/base"
    assert FleetLayout(["a"]).robot("zzz").map == "map/world"  # one robot: the one-robot paths, any namespace
    assert robot_of("sapling/b/sim/odom") == "b" and robot_of("sapling/a/map/full") is None
    assert robot_of("sapling/a/explore/frontiers/local") == "a" and robot_of("sapling/a/log/mapper") is None
    with pytest.raises(ValueError, match="robot name 'a b' must be letters"):
        FleetLayout(["a b", "c"])


def test_the_recorder_names_its_namespaces_once() -> None:
    assert fleet_names("robot0", "") == ["robot0"]
    assert fleet_names("robot0", "robot0, robot1,robot2,robot1") == ["robot0", "robot1", "robot2"]
    assert namespaces("robot0", ["robot0", "robot1"]) == ["sapling/robot0/**", "sapling/robot1/**"]
    assert namespaces("run", ["robot0"]) == ["sapling/run/**", "sapling/robot0/**"]
    with pytest.raises(ValueError, match=r"--robots: robot name 'r/1' must be letters"):
        fleet_names("robot0", "robot0,r/1")


def test_the_recorder_refuses_a_bad_robot_name(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        recorder_main(["--out", str(tmp_path / "x"), "--robots", "robot0,no good"])
    assert exc.value.code == 2
    assert "--robots: robot name 'no good' must be letters, digits" in capsys.readouterr().err


def test_the_recorder_process_records_every_robot_of_its_fleet(bus_pair, tmp_path, wait_for) -> None:
    """``--robots`` makes the recorder hear each robot's namespace (and no other): the MCAP keeps each robot's
    topics, the .rrd draws each robot apart."""
    listen_cfg, connect_cfg = bus_pair
    run = listen_cfg.robot
    fleet = (run, f"{run}-b", f"{run}-c")
    out = tmp_path / "run"
    items = fleet_messages(run, fleet, n_odom=5)
    stranger = Keys(run).member(f"{run}-x").odom  # a robot of another run on the same bus
    with Node("tester", listen_cfg, handle_signals=False) as node:
        watch = Watch(node)
        rec = Recorder(out, connect_cfg, 0.3, "--robots", ",".join(fleet))
        try:
            assert watch.ready.wait(30), f"the recorder never became ready:\n{rec.output()}"
            for key, msg in items:
                node.publish(key, msg)
            node.publish(stranger, m.Odometry(stamp_ns=1, x=1.0))
            assert wait_for(lambda: any(s.written >= len(items) for s in watch.states), timeout=20), rec.output()
        finally:
            code = rec.stop() if rec.proc.poll() is None else rec.proc.returncode
        assert code == 0, rec.output()
    assert all(f"sapling/{n}/**" in rec.output() for n in fleet)
    topics = {c.topic: c.count for c in list_channels(out)}
    for name in fleet:
        assert topics[f"sapling/{name}/sim/odom"] == 5 and topics[f"sapling/{name}/nav/path"] == 1
    assert stranger not in topics
    assert rerun_cli("rrd", "verify", str(out / "run.rrd")).returncode == 0
    found = rows(out / "run.rrd")
    for i, name in enumerate(fleet):
        colors = last(found, f"/map/world/robots/{name}/trail", "LineStrips2D:colors")
        assert colors is not None and rgb(colors[0]) == FLEET_COLORS[i], name
    assert f"/map/world/robots/{run}-x/robot" not in found



def test_the_fleet_scene_of_the_screenshot_records(tmp_path) -> None:
    """``python -m tests.services.fleet_scene`` (what made docs/fleet-recording.png) still records cleanly."""
    sink = write_scene(tmp_path)
    assert sink.counts.written == len(fleet_scene()) and sink.counts.write_errors == 0
    found = rows(tmp_path / "run.rrd")
    for name in ROBOTS:
        assert len(last(found, f"/map/world/robots/{name}/trail", "LineStrips2D:strips")[0]) > 20
    assert "/map/world/doors" in found and "/world/movers" in found and "/map/world/grid" in found


def test_a_fleet_recording_replays_each_robot_under_its_own_or_a_new_name(bus_pair, tmp_path, wait_for) -> None:
    listen_cfg, connect_cfg = bus_pair
    items = fleet_messages()
    record_with_sink(tmp_path, items, FLEET)
    assert robot_namespaces(c.topic for c in list_channels(tmp_path)) == list(FLEET)
    got: list[str] = []
    with Node("listener", listen_cfg, handle_signals=False) as node:
        node.subscribe_checked("sapling/*/sim/odom", None, lambda k, _msg, _p: got.append(k))
        result = replay(tmp_path, connect_cfg, speed=None, keys=["odom"])
        assert result.complete and result.heard and result.sent == 45 and result.skipped == len(items) - 45
        assert wait_for(lambda: len(got) == 45)
        assert {k: got.count(k) for k in set(got)} == {f"sapling/{n}/sim/odom": 15 for n in FLEET}
        got.clear()
        result = replay(tmp_path, connect_cfg, speed=None, keys=["odom"], robot={"robot1": "r11"})
        assert result.sent == 45 and wait_for(lambda: len(got) == 45)
        assert {k: got.count(k) for k in set(got)} == {"sapling/robot0/sim/odom": 15, "sapling/r11/sim/odom": 15,
                                                       "sapling/robot2/sim/odom": 15}
    with pytest.raises(ReplayError, match=r"holds 3 robot namespaces \(robot0, robot1, robot2\): one --as-robot x "
                                          r"would merge them; rename each instead: --as-robot robot0=NEW0,"):
        replay(tmp_path, connect_cfg, robot="x")
    with pytest.raises(ReplayError, match=r"--as-robot renames 'robot7', which is not in the recording"):
        replay(tmp_path, connect_cfg, robot={"robot7": "r"})
    assert parse_as_robot("robot0=a, robot1=b") == {"robot0": "a", "robot1": "b"} and parse_as_robot("x") == "x"
    with pytest.raises(ReplayError, match=r"'robot1' is not OLD=NEW"):
        parse_as_robot("robot0=a,robot1")


def blueprint_views(rrd: Path) -> dict[str, tuple[str, str, list[str]]]:
    """The views of a recording's blueprint: {name: (kind, origin, contents queries)}."""
    reader = RrdReader(str(rrd))
    parts: dict[str, dict[str, Any]] = {}
    for chunk in reader.stream(store=reader.blueprints()[0]):
        if not chunk.entity_path.startswith("/view/"):
            continue
        view = chunk.entity_path.split("/")[2]
        batch = chunk.to_record_batch()
        for row in batch.select([n for n in batch.schema.names if ":" in n]).to_pylist():
            parts.setdefault(view, {}).update({k: v for k, v in row.items() if v is not None})
    return {p["ViewBlueprint:display_name"][0]: (p["ViewBlueprint:class_identifier"][0],  # /view/<id>/ViewContents
                                                 p["ViewBlueprint:space_origin"][0], p.get("ViewContents:query", []))
            for p in parts.values() if "ViewBlueprint:display_name" in p}


def test_the_fleet_blueprint_shows_every_robot(tmp_path) -> None:
    record_with_sink(tmp_path / "fleet", fleet_messages(), FLEET)
    views = blueprint_views(tmp_path / "fleet" / "run.rrd")
    assert views["map"] == ("2D", "map", ["$origin/**"])  # the whole map subtree: every robot's trail, path, goal
    assert views["3D scene"][:2] == ("3D", "world")
    for title, path in (("distance [m]", "distance_m"), ("base command", "commands/base"), ("arm q [rad]", "arm/q")):
        assert views[title] == ("TimeSeries", "fleet", [f"+ /fleet/{n}/{path}" for n in FLEET]), title
    assert views["fleet coverage"][1] == "metrics"
    record_with_sink(tmp_path / "one", fleet_messages(robots=("robot0",)), ("robot0",))
    one = blueprint_views(tmp_path / "one" / "run.rrd")
    assert one["coverage"][1] == "metrics" and one["arm q [rad]"][1] == "arm/q" and "distance [m]" not in one


@pytest.mark.parametrize("name", ["explore", "main", "tour"])
def test_shipped_launch_files_pass_the_fleet_to_the_recorder(name: str) -> None:
    recorder = load_launch(shipped_launch(name)).service("recorder")
    argv = recorder.argv({"python": "python", "run_dir": "/tmp/run", "live": "", "robots": "robot0,robot1"})
    args = build_parser().parse_args(argv[3:])  # after "python -m services.recorder"
    assert args.robots == "robot0,robot1" and fleet_names("robot0", args.robots) == ["robot0", "robot1"]
