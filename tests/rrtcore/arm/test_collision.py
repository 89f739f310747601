"""The arm collision model: hand-built cases, analytic distances, dense point sampling and brute-force FCL."""

from __future__ import annotations

import itertools
import math

import fcl
import numpy as np
import pytest
from numpy.typing import NDArray

import rrtcore.arm.collision as collision_module
from rrtcore.arm.collision import (
    TOOL_LENGTH,
    TOOL_OFFSET,
    TOOL_RADIUS,
    ArmCollisionModel,
    CollisionPair,
    ToolGeometry,
    base_box,
)
from rrtcore.arm.constants import ARM_LOWER_LIMITS, ARM_STOW, ARM_UPPER_LIMITS, BASE
from rrtcore.arm.description import link_shapes
from rrtcore.arm.errors import ArmCollisionError, ArmError, ArmSceneError
from rrtcore.arm.mdh import fk_mdh_batch
from rrtcore.arm.obstacles import BoxObstacle, CylinderObstacle, Obstacle, SphereObstacle

Q0 = np.zeros(6)
FOREARM_Z = 0.509  # [m] height of the horizontal forearm at q = 0 (d1 + a2)
TOOL_TIP_X = 0.2289 + 0.055 + TOOL_OFFSET + TOOL_LENGTH  # [m] the tool's end face at q = 0 (along +x)


@pytest.fixture(scope="module")
def free_model() -> ArmCollisionModel:
    return ArmCollisionModel()


def _q(*values: float) -> NDArray[np.float64]:
    return np.array(values, dtype=np.float64)


def test_every_name_in_all_imports() -> None:
    for name in collision_module.__all__:
        assert hasattr(collision_module, name), name


# ------------------------------------------------------------------------------------------ conventions
def test_base_box_lies_below_frame_0() -> None:
    box = base_box()
    assert box.size == pytest.approx((BASE.length, BASE.width, BASE.height))
    assert box.center == pytest.approx((-0.1, 0.0, -BASE.height / 2))  # frame {0} is 0.1 m ahead of the centre
    assert box.aabb()[1][2] == pytest.approx(0.0)  # the deck is at z = 0


def test_allowed_pairs_are_the_structural_overlaps(free_model: ArmCollisionModel) -> None:
    assert set(free_model.allowed_self_pairs) == {
        ("link2.housing", "link0.segment"),
        ("link2.segment", "link0.segment"),
        ("link5.housing", "link3.segment"),
        ("link5.segment", "link3.segment"),
        ("tool.tool", "link5.segment"),
    }
    checked = free_model.checked_self_pairs
    bodies = {name: i for i, name in enumerate(collision_module.BODY_NAMES)}
    for a, b in checked:
        assert abs(bodies[a.split(".")[0]] - bodies[b.split(".")[0]]) > 1, (a, b)  # never adjacent
    assert not set(checked) & set(free_model.allowed_self_pairs)
    assert len(checked) == 42


@pytest.mark.parametrize("q", [Q0, ARM_STOW], ids=["zero", "stow"])
def test_home_and_stow_are_free(free_model: ArmCollisionModel, q: NDArray[np.float64]) -> None:
    assert not free_model.in_collision(q)
    report = free_model.check(q)
    assert not report.in_collision and str(report) == "collision-free"
    # the closest checked pair is the flange to the forearm's end cap: 55 - 35 - 8 mm
    assert free_model.min_distance(q) == pytest.approx(0.012, abs=1e-6)


def test_wrong_shapes_and_bad_arguments() -> None:
    with pytest.raises(ArmError, match=r"q must have shape \(6,\); got shape \(5,\)"):
        ArmCollisionModel().in_collision(np.zeros(5))
    with pytest.raises(ArmSceneError, match=r"clearance: must be a finite number >= 0 \[m\]; got -0.01"):
        ArmCollisionModel(clearance=-0.01)
    with pytest.raises(ArmSceneError, match=r"obstacles\[1\]: must be a BoxObstacle"):
        ArmCollisionModel([SphereObstacle((1, 1, 1), 0.1), (1, 2, 3)])
    with pytest.raises(ArmSceneError, match=r"obstacles\[0\]\.size"):
        ArmCollisionModel([{"type": "box", "center": [0, 0, 0], "size": [1, 1]}])
    with pytest.raises(ArmSceneError, match=r"tool\.radius: must be a finite number > 0 \[m\]; got 0"):
        ToolGeometry(radius=0)
    with pytest.raises(ArmSceneError, match="table: must be a BoxObstacle or None"):
        ArmCollisionModel(table=SphereObstacle((0, 0, 0), 1.0))  # type: ignore[arg-type]
    with pytest.raises(ArmError, match="resolution must be a finite number > 0"):
        ArmCollisionModel().edge_free(Q0, Q0, resolution=0.0)


# ------------------------------------------------------------------------------------- hand-built cases
PLATE = BoxObstacle((0.22, 0.0, FOREARM_Z), (0.2, 0.005, 0.12))  # 5 mm thick, in the x-z plane at y = 0


def test_thin_plate_is_caught_by_in_collision_and_by_edge_free() -> None:
    model = ArmCollisionModel([PLATE])
    left, right = _q(0.5, 0, 0, 0, 0, 0), _q(-0.5, 0, 0, 0, 0, 0)
    assert model.in_collision(Q0)
    assert CollisionPair("link3", "obstacle[0]", "box") in model.check(Q0).pairs
    assert not model.in_collision(left) and not model.in_collision(right)
    assert not model.edge_free(left, right)
    assert not model.edge_free(right, left)
    # the resolution is what catches it: checking the two ends only misses the plate
    assert model.edge_free(left, right, resolution=10.0)
    # the step count follows the sweep bound: 1 rad of joint 1, R_1 ~ 0.58 m, 5 mm steps
    assert model.edge_steps(left, right) == math.ceil(model.sweep_radii[0] / 0.005)
    assert model.edge_free(left, _q(0.35, 0, 0, 0, 0, 0))


def test_sphere_and_cylinder_obstacles() -> None:
    sphere = SphereObstacle((0.15, 0.0, FOREARM_Z + 0.06), 0.03)  # touching the forearm from above, 5 mm deep
    cylinder = CylinderObstacle((0.15, 0.0, FOREARM_Z), 0.02, 0.3)  # upright, through the forearm
    report = ArmCollisionModel([sphere, cylinder]).check(Q0)
    assert report.pairs == (CollisionPair("link3", "obstacle[0]", "sphere"),
                            CollisionPair("link3", "obstacle[1]", "cylinder"))
    assert str(report) == "link3 vs obstacle[0] (sphere); link3 vs obstacle[1] (cylinder)"
    # moved 5 mm clear of the forearm capsule (radius 0.035): free, at the analytic distance
    beside = CylinderObstacle((0.15, 0.035 + 0.02 + 0.005, FOREARM_Z), 0.02, 0.3)
    above = SphereObstacle((0.15, 0.0, FOREARM_Z + 0.035 + 0.03 + 0.005), 0.03)
    for ob, tol in ((beside, 1e-4), (above, 1e-6)):  # FCL's GJK distance between curved sides: ~2 % high
        model = ArmCollisionModel([ob])
        assert not model.in_collision(Q0)
        assert model.min_distance(Q0, include_self=False) == pytest.approx(0.005, abs=tol)
        assert ArmCollisionModel([ob], clearance=0.0049).in_collision(Q0) is False
        assert ArmCollisionModel([ob], clearance=0.0051).in_collision(Q0) is True


@pytest.mark.parametrize("gap", [0.003, 0.02, 0.1])
def test_min_distance_to_a_sphere_in_front_of_the_flange(gap: float) -> None:
    radius = 0.04
    model = ArmCollisionModel([SphereObstacle((TOOL_TIP_X + gap + radius, 0.0, FOREARM_Z), radius)])
    assert model.min_distance(Q0, include_self=False) == pytest.approx(gap, abs=1e-6)
    assert model.min_distance(Q0) == pytest.approx(min(gap, 0.012), abs=1e-6)
    assert model.in_collision(Q0) is False


def test_min_distance_is_zero_in_collision() -> None:
    model = ArmCollisionModel([SphereObstacle((TOOL_TIP_X, 0.0, FOREARM_Z), 0.03)])
    assert model.in_collision(Q0)
    assert model.min_distance(Q0) == 0.0
    assert ArmCollisionModel(include_base=False).min_distance(_q(0, 0, 0, 0, 2.05, 0)) == 0.0  # self


def test_clearance_inflation() -> None:
    box = BoxObstacle((TOOL_TIP_X + 0.01 + 0.05, 0.0, FOREARM_Z), (0.1, 0.1, 0.1))  # face 1 cm from the tool tip
    assert not ArmCollisionModel([box]).in_collision(Q0)
    assert not ArmCollisionModel([box], clearance=0.005).in_collision(Q0)
    model = ArmCollisionModel([box], clearance=0.02)
    assert model.in_collision(Q0)
    assert model.check(Q0).pairs == (CollisionPair("tool", "obstacle[0]", "box"),)
    assert model.min_distance(Q0, include_self=False) == pytest.approx(0.01, abs=1e-6)  # nominal, no margin
    # self-collision takes no margin: the straight wrist stays free at any clearance
    assert not ArmCollisionModel(clearance=0.05).in_collision(Q0)


def test_folded_arm_into_the_base() -> None:
    """Upper arm leaning back, elbow folded down, wrist bent further: the tool hits the deck. (The forearm
    itself cannot reach the deck: its lowest point stays 0.284 - 0.2289 - 0.035 = 20 mm above it.)"""
    q = _q(0, math.pi / 2, 2.6, 0, 1.2, 0)
    assert np.all((q >= ARM_LOWER_LIMITS) & (q <= ARM_UPPER_LIMITS))
    model = ArmCollisionModel()
    assert model.check(q).pairs == (CollisionPair("tool", "base", "base"),)
    assert str(model.check(q)) == "tool vs base"
    assert not ArmCollisionModel(include_base=False).in_collision(q)
    message = r"start q = \[0, 1.571, 2.6, 0, 1.2, 0\] is in collision: tool vs base"
    with pytest.raises(ArmCollisionError, match=message):
        model.require_free(q, what="start")
    model.require_free(Q0)


def test_self_collisions_within_the_limits(free_model: ArmCollisionModel) -> None:
    # forearm folded onto the upper arm (q3 near its -80 deg limit): the wrist lands on the shoulder
    folded = _q(0, 0, math.radians(-79), 0, 0, 0)
    pairs = free_model.check(folded).pairs
    assert CollisionPair("link4", "link2", "self") in pairs
    assert CollisionPair("link5", "link1", "self") in pairs
    assert all(p.kind == "self" for p in pairs)
    # the wrist bent back (q5 = 117 deg of 120): the flange disc meets the forearm
    bent = _q(0.3, 0.2, 0.4, 1.0, math.radians(117), 0.5)
    assert free_model.check(bent).pairs == (CollisionPair("link6", "link3", "self"),)
    assert not free_model.in_collision(_q(0.3, 0.2, 0.4, 1.0, math.radians(100), 0.5))


def test_tool_geometry() -> None:
    just_past_flange = SphereObstacle((0.2839 + TOOL_OFFSET + 0.03, 0.0, FOREARM_Z + TOOL_RADIUS + 0.01), 0.0125)
    assert ArmCollisionModel([just_past_flange]).in_collision(Q0)
    assert not ArmCollisionModel([just_past_flange], tool=ToolGeometry(length=0.0)).in_collision(Q0)
    assert ToolGeometry() == ToolGeometry(TOOL_RADIUS, TOOL_LENGTH, TOOL_OFFSET)


def test_set_obstacles_keeps_the_arm() -> None:
    model = ArmCollisionModel()
    assert not model.in_collision(Q0)
    model.set_obstacles([PLATE])
    assert model.obstacles == (PLATE,) and model.in_collision(Q0)
    model.set_obstacles([{"type": "sphere", "center": [2.0, 0.0, 0.0], "radius": 0.1}])
    assert not model.in_collision(Q0)
    table = BoxObstacle((0.4, 0.0, FOREARM_Z), (0.2, 0.2, 0.02))
    pairs = ArmCollisionModel(table=table).check(Q0).pairs
    assert CollisionPair("tool", "table", "table") in pairs and all(p.kind == "table" for p in pairs)
    assert pairs[-1].label == "tool vs table"


# ------------------------------------------------------------------------- against independent models
def _local_points(spacing: float = 0.006) -> list[tuple[str, int, NDArray[np.float64]]]:
    """(body, frame, (k, 3) points) on the surface and axis of every part, from link_shapes() directly."""

    def cylinder(radius: float, z0: float, z1: float, caps: bool) -> NDArray[np.float64]:
        n_ring = 48
        phi = np.linspace(0, 2 * np.pi, n_ring, endpoint=False)
        zs = np.linspace(z0, z1, max(2, math.ceil((z1 - z0) / spacing) + 1))
        ring = np.stack([radius * np.cos(phi), radius * np.sin(phi)], axis=1)
        side = [np.column_stack([ring, np.full(n_ring, z)]) for z in zs]
        axis = [np.column_stack([np.zeros(len(zs)), np.zeros(len(zs)), zs])]
        out = side + axis
        if caps:
            for rr in np.linspace(0, radius, max(2, math.ceil(radius / spacing) + 1))[1:-1]:
                for z in (z0, z1):
                    out.append(np.column_stack([rr / radius * ring, np.full(n_ring, z)]))
        return np.vstack(out)

    def hemisphere(radius: float, z: float, sign: float) -> NDArray[np.float64]:
        n = 400
        i = np.arange(n) + 0.5
        polar = np.arccos(1 - i / n)  # [0, pi/2]: the upper half, evenly spread
        az = np.pi * (1 + 5**0.5) * i
        pts = radius * np.column_stack([np.sin(polar) * np.cos(az), np.sin(polar) * np.sin(az), np.cos(polar)])
        pts[:, 2] = z + sign * pts[:, 2]
        return pts

    def rotation_to(direction: NDArray[np.float64]) -> NDArray[np.float64]:
        z = direction / np.linalg.norm(direction)
        helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = np.cross(helper, z)
        x /= np.linalg.norm(x)
        return np.column_stack([x, np.cross(z, x), z])

    out = []
    for s in link_shapes():
        h = s.housing_half_length
        out.append((s.name, s.index, cylinder(s.radius, -h, h, caps=True)))
        if s.has_segment:
            length = s.segment_length
            pts = np.vstack([cylinder(s.radius, 0.0, length, caps=False), hemisphere(s.radius, 0.0, -1.0),
                             hemisphere(s.radius, length, 1.0)])
            out.append((s.name, s.index, pts @ rotation_to(np.asarray(s.segment_end)).T))
    out.append(("tool", 6, cylinder(TOOL_RADIUS, TOOL_OFFSET, TOOL_OFFSET + TOOL_LENGTH, caps=True)))
    return out


def _signed_distance(ob: Obstacle, p: NDArray[np.float64]) -> NDArray[np.float64]:
    """(k,) signed distance [m] of points p (k, 3) to an obstacle (negative inside)."""
    c = np.asarray(ob.center)
    if isinstance(ob, SphereObstacle):
        return np.linalg.norm(p - c, axis=1) - ob.radius
    if isinstance(ob, BoxObstacle):
        d = np.abs(p - c) - np.asarray(ob.size) / 2
    else:
        d = np.column_stack([np.linalg.norm(p[:, :2] - c[:2], axis=1) - ob.radius,
                             np.abs(p[:, 2] - c[2]) - ob.height / 2])
    return np.linalg.norm(np.maximum(d, 0.0), axis=1) + np.minimum(d.max(axis=1), 0.0)


def test_in_collision_matches_dense_point_sampling(rng: np.random.Generator) -> None:
    obstacles: tuple[Obstacle, ...] = (
        BoxObstacle((0.35, 0.0, 0.05), (0.3, 0.6, 0.1)),
        SphereObstacle((0.0, 0.3, 0.45), 0.12),
        CylinderObstacle((-0.25, -0.25, 0.3), 0.08, 0.6),
        BoxObstacle((0.2, -0.3, 0.6), (0.25, 0.005, 0.4)),  # a thin plate
    )
    env = {"base": base_box()} | {f"obstacle[{i}]": ob for i, ob in enumerate(obstacles)}
    model = ArmCollisionModel(obstacles)
    clouds = _local_points()
    qs = rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, (200, 6))
    frames = np.concatenate([np.broadcast_to(np.eye(4), (len(qs), 1, 4, 4)), fk_mdh_batch(qs)[:, :-1]], axis=1)
    sampled_hits = 0
    for q, f in zip(qs, frames, strict=True):
        report = model.check(q)
        assert model.in_collision(q) == report.in_collision
        model_pairs = {(p.first, p.second) for p in report.pairs if p.kind != "self"}
        depth: dict[tuple[str, str], float] = {}
        for body, frame, pts in clouds:
            world = pts @ f[frame, :3, :3].T + f[frame, :3, 3]
            for name, ob in env.items():
                if name == "base" and body in ("link0", "link1"):
                    continue
                key = (body, name)
                depth[key] = min(depth.get(key, np.inf), float(_signed_distance(ob, world).min()))
        sampled = {key for key, d in depth.items() if d < 0.0}
        sampled_hits += bool(sampled)
        assert sampled <= model_pairs, (q, sampled - model_pairs)  # the model misses nothing the points see
        for key in model_pairs - sampled:  # what the points miss is a shallow contact between samples
            assert depth[key] < 0.006, (q, key, depth[key])
    assert sampled_hits > 40  # the scene is busy enough for the comparison to mean something


def _brute_self_pairs() -> tuple[list[tuple[int, fcl.CollisionObject, NDArray[np.float64]]], list[tuple[int, int]]]:
    """(frame, FCL object, local pose) of every part, from link_shapes() directly, and the part pairs to check:
    non-adjacent bodies, minus the five structural overlaps."""
    parts: list[tuple[int, int, str, fcl.CollisionGeometry, NDArray[np.float64]]] = []  # body, frame, name, ...
    for s in link_shapes():
        parts.append((s.index, s.index, f"{s.name}.housing", fcl.Cylinder(s.radius, 2 * s.housing_half_length),
                      np.eye(4)))
        if s.has_segment:
            z = np.asarray(s.segment_end) / s.segment_length
            x = np.cross([1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0], z)
            x /= np.linalg.norm(x)
            local = np.eye(4)
            local[:3, :3] = np.column_stack([x, np.cross(z, x), z])
            local[:3, 3] = np.asarray(s.segment_end) / 2
            parts.append((s.index, s.index, f"{s.name}.segment", fcl.Capsule(s.radius, s.segment_length), local))
    tool_local = np.eye(4)
    tool_local[2, 3] = TOOL_OFFSET + TOOL_LENGTH / 2
    parts.append((7, 6, "tool.tool", fcl.Cylinder(TOOL_RADIUS, TOOL_LENGTH), tool_local))
    allowed = {("link0.segment", "link2.housing"), ("link0.segment", "link2.segment"),
               ("link3.segment", "link5.housing"), ("link3.segment", "link5.segment"),
               ("link5.segment", "tool.tool")}
    pairs = [(i, j) for i, j in itertools.combinations(range(len(parts)), 2)
             if abs(parts[i][0] - parts[j][0]) > 1 and (parts[i][2], parts[j][2]) not in allowed]
    return [(frame, fcl.CollisionObject(geom), local) for _, frame, _, geom, local in parts], pairs


def test_self_collision_matches_brute_force_fcl(rng: np.random.Generator) -> None:
    """Every checked part pair through FCL, without the model's AABB filter or one-joint lookups; also far
    outside the joint limits, where the lookups' symmetry argument must still hold."""
    model = ArmCollisionModel(include_base=False)
    objs, pairs = _brute_self_pairs()
    qs = np.vstack([rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, (250, 6)), rng.uniform(-np.pi, np.pi, (150, 6))])
    frames = np.concatenate([np.broadcast_to(np.eye(4), (len(qs), 1, 4, 4)), fk_mdh_batch(qs)[:, :-1]], axis=1)
    expected = np.zeros(len(qs), dtype=bool)
    for b, f in enumerate(frames):
        for frame, obj, local in objs:
            pose = f[frame] @ local
            obj.setTransform(fcl.Transform(pose[:3, :3], pose[:3, 3]))
        expected[b] = any(fcl.collide(objs[i][1], objs[j][1], fcl.CollisionRequest(), fcl.CollisionResult())
                          for i, j in pairs)
    got = np.array([model.in_collision(q) for q in qs])
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(model.in_collision_batch(qs), expected)
    assert 0.1 < expected.mean() < 0.9


def test_sweep_radii_bound_point_motion(free_model: ArmCollisionModel, rng: np.random.Generator) -> None:
    clouds = _local_points(spacing=0.02)
    radii = free_model.sweep_radii
    assert radii[0] == pytest.approx(0.2289 + 0.055 + math.hypot(TOOL_OFFSET + TOOL_LENGTH, TOOL_RADIUS) + 0.225,
                                     abs=1e-9)

    def points(q: NDArray[np.float64]) -> NDArray[np.float64]:
        f = np.concatenate([np.eye(4)[None], fk_mdh_batch(q)[:-1]])
        return np.vstack([pts @ f[frame, :3, :3].T + f[frame, :3, 3] for _, frame, pts in clouds])

    for _ in range(30):
        q = rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS)
        dq = rng.uniform(-0.05, 0.05, 6)
        moved = np.linalg.norm(points(q + dq) - points(q), axis=1).max()
        assert moved <= np.abs(dq) @ radii + 1e-12


def test_edge_free_agrees_with_dense_checks(rng: np.random.Generator) -> None:
    """Random edges near obstacles: an edge found free at clearance 1 cm has no contact with the nominal
    obstacles at 20x finer steps; an edge found blocked has a colliding sample at that clearance."""
    obstacles = (BoxObstacle((0.3, 0.0, 0.3), (0.2, 0.005, 0.3)), SphereObstacle((0.2, 0.25, 0.4), 0.06))
    guarded = ArmCollisionModel(obstacles, clearance=0.01)
    nominal = ArmCollisionModel(obstacles)
    outcomes = set()
    for _ in range(60):
        q0 = rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS) * 0.5
        q1 = np.clip(q0 + rng.uniform(-0.6, 0.6, 6), ARM_LOWER_LIMITS, ARM_UPPER_LIMITS)
        if guarded.in_collision(q0) or guarded.in_collision(q1):
            continue
        free = guarded.edge_free(q0, q1)
        outcomes.add(free)
        n = 20 * guarded.edge_steps(q0, q1)
        dense = q0 + np.linspace(0, 1, n + 1)[:, None] * (q1 - q0)
        if free:
            assert not nominal.in_collision_batch(dense).any()
        else:
            assert guarded.in_collision_batch(dense).any()
    assert outcomes == {True, False}


def test_the_benchmark_runs(capsys: pytest.CaptureFixture[str]) -> None:
    from rrtcore.arm.bench_collision import main

    main(["--n", "20"])
    out = capsys.readouterr().out
    for name in ("in_collision", "min_distance", "edge_free"):
        assert f"  {name} " in out
