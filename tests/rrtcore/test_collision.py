"""ObstacleChecker: exact segment tests against dense sampling and an independent oracle written here.

Obstacles are closed sets (touching counts). The oracle functions below (point-in-box, point-in-ball,
distance to a box by clamping, distance to a ball) are deliberately independent of the checker's code.
Coordinates are drawn partly from a coarse lattice (multiples of 1/4) so that faces, edges and
tangencies coincide exactly with segment coordinates often, which is where slab tests go wrong.

A "free" answer must have no dense sample deeper than DEPTH_TOL = 1e-12 m in an obstacle: whether a
zero-depth touch of a curved surface, or of a box edge crossed obliquely, is seen is decided by float
rounding (and the code paths round differently). A segment lying in a box face plane (a zero direction
component) is exact, so there every touching sample must be detected.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rrtcore import collision
from rrtcore.collision import CollisionChecker, ObstacleChecker
from rrtcore.kernels.checker import CompiledObstacleChecker

N_SAMPLES = 4000
BOUND = 6.0  # every world's bounds are [-BOUND, BOUND]^d; obstacles and segments stay inside
EPS_T = 1e-9  # slack on the segment parameter
EPS_X = 1e-9  # slack on distances [m]
DEPTH_TOL = 1e-12  # [m]: shallower contacts are grazes, decided by float rounding


# -- the independent oracle --------------------------------------------------------------------------
def inside_any(points: np.ndarray, lo: np.ndarray, hi: np.ndarray, centers: np.ndarray,
               radii: np.ndarray) -> np.ndarray:
    """(n,) True where a point lies in some closed box or closed ball (direct definition)."""
    inside = np.zeros(points.shape[0], dtype=bool)
    for blo, bhi in zip(lo, hi, strict=True):
        inside |= np.all((points >= blo) & (points <= bhi), axis=1)
    for c, r in zip(centers, radii, strict=True):
        inside |= ((points - c) ** 2).sum(axis=1) <= r * r
    return inside


def distance_to_obstacles(p: np.ndarray, lo: np.ndarray, hi: np.ndarray, centers: np.ndarray,
                          radii: np.ndarray) -> float:
    """Euclidean distance from p to the nearest obstacle (0 inside); inf without obstacles."""
    best = math.inf
    for blo, bhi in zip(lo, hi, strict=True):
        best = min(best, float(np.linalg.norm(p - np.clip(p, blo, bhi))))
    for c, r in zip(centers, radii, strict=True):
        best = min(best, max(float(np.linalg.norm(p - c)) - r, 0.0))
    return best


def penetration(points: np.ndarray, a: np.ndarray, b: np.ndarray, world: dict) -> np.ndarray:
    """(n,) how deep each point of segment a->b lies inside its deepest obstacle (< 0 outside, >= 0 inside).

    Depth in a box is the distance to its nearest face, except along axes in which the segment does not
    move (a[k] == b[k]): there the coordinate is exact and constant, so membership along that axis is exact
    and counts as infinitely deep. Depth in a ball is r - |p - c|.
    """
    flat = a == b
    depth = np.full(points.shape[0], -np.inf)
    for blo, bhi in zip(world["lo"], world["hi"], strict=True):
        per_axis = np.minimum(points - blo, bhi - points)  # (n, d)
        per_axis = np.where(flat, np.where(per_axis >= 0.0, np.inf, -np.inf), per_axis)
        depth = np.maximum(depth, per_axis.min(axis=1))
    for c, r in zip(world["centers"], world["radii"], strict=True):
        depth = np.maximum(depth, r - np.sqrt(((points - c) ** 2).sum(axis=1)))
    return depth


def dense_samples(a: np.ndarray, b: np.ndarray, world: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample parameters (both end points included), closed membership, and must-detect flags per sample.

    A sample must be detected when it is deeper than ``DEPTH_TOL`` in an obstacle: exact touching of a
    curved surface or of a box edge/corner crossed obliquely is decided by float rounding either way.
    Touching a box face plane that the segment lies in is exact (see :func:`penetration`) and must be
    detected.
    """
    ts = np.linspace(0.0, 1.0, N_SAMPLES + 1)
    pts = a + ts[:, None] * (b - a)
    pts[0], pts[-1] = a, b  # exactly (a + 1 * (b - a) may differ from b by an ulp)
    inside = inside_any(pts, world["lo"], world["hi"], world["centers"], world["radii"])
    depth = penetration(pts, a, b, world)
    return ts, inside, inside & (depth > DEPTH_TOL)


def make(world: dict, n_dummies: int = 0, cls: type[ObstacleChecker] = ObstacleChecker) -> ObstacleChecker:
    """A checker over the world, plus n_dummies tiny boxes far outside the bounds (forces the numpy path);
    ``cls``: the reference ObstacleChecker or the CompiledObstacleChecker."""
    d = world["dim"]
    lo, hi = world["lo"], world["hi"]
    if n_dummies:
        far = 100.0 + np.arange(n_dummies, dtype=float)[:, None] * np.ones(d)
        lo, hi = np.vstack([lo, far]), np.vstack([hi, far + 0.5])
    bounds = np.tile([-BOUND, BOUND], (d, 1))
    return cls(bounds, lo, hi, world["centers"], world["radii"])


def compiled_twin(chk: ObstacleChecker) -> CompiledObstacleChecker:
    """The compiled checker over the same world as ``chk``."""
    return CompiledObstacleChecker(chk.bounds, chk.box_lo, chk.box_hi, chk.ball_centers, chk.ball_radii)


# -- strategies ----------------------------------------------------------------------------------------
LATTICE = st.integers(-16, 16).map(lambda k: k / 4.0)
# Tiny coordinates are flushed to 0: direction components below ~1e-154 underflow |d|^2 (see
# test_tiny_segment_toward_ball_does_not_crash); they are not what these properties are about.
coords = st.one_of(LATTICE, st.floats(-4.5, 4.5, allow_nan=False, allow_infinity=False).map(
    lambda x: x if abs(x) >= 1e-6 else 0.0))
sizes = st.one_of(st.integers(1, 10).map(lambda k: k / 4.0), st.floats(0.01, 3.0))


@st.composite
def worlds(draw: st.DrawFn, dims: tuple[int, ...] = (2, 3), max_boxes: int = 4, max_balls: int = 3,
           min_obstacles: int = 0) -> dict:
    d = draw(st.sampled_from(dims))
    nb = draw(st.integers(0, max_boxes))
    nk = draw(st.integers(max(0, min_obstacles - nb), max_balls))
    lo = np.array([[draw(coords) for _ in range(d)] for _ in range(nb)]).reshape(nb, d)
    hi = lo + np.array([[draw(sizes) for _ in range(d)] for _ in range(nb)]).reshape(nb, d)
    centers = np.array([[draw(coords) for _ in range(d)] for _ in range(nk)]).reshape(nk, d)
    radii = np.array([draw(sizes) for _ in range(nk)], dtype=float).reshape(nk)
    return {"dim": d, "lo": lo, "hi": hi, "centers": centers, "radii": radii}


@st.composite
def segments(draw: st.DrawFn, world: dict) -> tuple[np.ndarray, np.ndarray]:
    """A segment; often with some zero direction components, sometimes pinned to an obstacle face/edge."""
    d = world["dim"]
    a = np.array([draw(coords) for _ in range(d)])
    b = np.array([draw(coords) for _ in range(d)])
    kind = draw(st.sampled_from(["free", "flat", "face", "point"]))
    if kind == "point":
        b = a.copy()
    elif kind in ("flat", "face"):
        axes = [k for k in range(d) if draw(st.booleans())] or [draw(st.integers(0, d - 1))]
        for k in axes:
            value = a[k]
            if kind == "face" and world["lo"].shape[0]:
                i = draw(st.integers(0, world["lo"].shape[0] - 1))
                value = world[draw(st.sampled_from(["lo", "hi"]))][i, k]
            a[k] = b[k] = value
    return a, b


@st.composite
def world_and_segment(draw: st.DrawFn, **kw: object) -> tuple[dict, np.ndarray, np.ndarray]:
    world = draw(worlds(**kw))
    a, b = draw(segments(world))
    return world, a, b


# -- exactness against dense sampling ---------------------------------------------------------------------
class Samples:
    """Dense samples of one segment and which of them must be detected (computed once, judged many times)."""

    def __init__(self, world: dict, a: np.ndarray, b: np.ndarray) -> None:
        self.world, self.a, self.b = world, a, b
        self.ts, _, self.must = dense_samples(a, b, world)

    def check(self, t: float, what: str = "") -> None:
        """The exactness contract of a first-hit result t for the segment."""
        where = f"{what} a={self.a.tolist()} b={self.b.tolist()}: "
        ts, must, w = self.ts, self.must, self.world
        if t > 1.0:
            assert t == math.inf, f"{where}free segments report inf, got {t}"
            assert not must.any(), f"{where}reported free but sample t={ts[must.argmax()]} is inside an obstacle"
            return
        assert 0.0 <= t <= 1.0, f"{where}t={t}"
        p = self.a + t * (self.b - self.a)
        dist = distance_to_obstacles(p, w["lo"], w["hi"], w["centers"], w["radii"])
        assert dist <= EPS_X, f"{where}reported hit at t={t} but a + t(b-a) = {p} is {dist} from every obstacle"
        early = must & (ts < t - EPS_T)
        assert not early.any(), f"{where}reported first hit at t={t} but sample t={ts[early.argmax()]} is inside"

    def check_free(self, free: bool, what: str = "") -> None:
        """The contract of a yes/no answer: free only if nothing is deep inside; blocked only if touching.

        A blocked segment comes within rounding of an obstacle; its nearest dense sample is then at
        most half a sample spacing farther (the distance is 1-Lipschitz along the segment).
        """
        where = f"{what} a={self.a.tolist()} b={self.b.tolist()}: "
        if free:
            assert not self.must.any(), f"{where}said free but sample t={self.ts[self.must.argmax()]} is inside"
            return
        w = self.world
        pts = self.a + self.ts[:, None] * (self.b - self.a)
        dist = np.full(pts.shape[0], np.inf)
        for blo, bhi in zip(w["lo"], w["hi"], strict=True):
            dist = np.minimum(dist, np.linalg.norm(pts - np.clip(pts, blo, bhi), axis=1))
        for c, r in zip(w["centers"], w["radii"], strict=True):
            dist = np.minimum(dist, np.maximum(np.linalg.norm(pts - c, axis=1) - r, 0.0))
        slack = float(np.linalg.norm(self.b - self.a)) / N_SAMPLES + EPS_X
        assert dist.min() <= slack, f"{where}said blocked but the segment stays {dist.min()} from every obstacle"

    def check_agree(self, results: dict[str, float]) -> None:
        """Every result honours the contract, and all agree to 1e-12 except about zero-depth touches."""
        ref_name, ref = next(iter(results.items()))
        for name, t in results.items():
            self.check(t, name)
            if t == ref or (math.isfinite(t) and math.isfinite(ref) and abs(t - ref) <= 1e-12):
                continue
            # the paths round the slab and the quadratic differently, so they may disagree about a graze;
            # then nothing may be deep between the two answers
            lo_t, hi_t = min(t, ref), min(max(t, ref), 1.0)
            between = self.must & (self.ts >= lo_t) & (self.ts < hi_t - EPS_T)
            assert not between.any(), (f"{ref_name} {ref} vs {name} {t} for a={self.a.tolist()} "
                                       f"b={self.b.tolist()}; sample t={self.ts[between.argmax()]} is inside")


def yes_no(chk: ObstacleChecker, a: np.ndarray, b: np.ndarray) -> dict[str, bool]:
    """``segments_free`` of a->b alone (the float loop in small 2D/3D worlds) and in a batch big enough
    for the numpy separating-axis code (the same segment repeated; every answer must be the same)."""
    n = collision.SMALL_BATCH + 1
    batch = chk.segments_free(np.tile(a, (n, 1)), np.tile(b, (n, 1)))
    assert batch.shape == (n,) and (batch == batch[0]).all()
    return {"alone": bool(chk.segments_free(a[None], b[None])[0]), "batch": bool(batch[0])}


def yes_no_paths(world: dict, a: np.ndarray, b: np.ndarray) -> dict[str, bool]:
    """``segments_free`` of a->b by every code path, in the small world and in the >48-obstacle one."""
    out = {f"small {k}": v for k, v in yes_no(make(world), a, b).items()}
    out.update({f"big {k}": v for k, v in yes_no(make(world, n_dummies=collision.SCALAR_MAX_OBSTACLES + 1),
                                                  a, b).items()})
    out.update({f"compiled {k}": v for k, v in yes_no(make(world, cls=CompiledObstacleChecker), a, b).items()})
    return out


def all_paths(world: dict, a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """First hit of a->b by every code path of ObstacleChecker."""
    small = make(world)
    big = make(world, n_dummies=collision.SCALAR_MAX_OBSTACLES + 1)
    assert small.segment_first_hit.__name__.startswith("_first_hit_")  # the float-loop fast path is in use
    filtered = big.segment_first_hit.__name__ == "_first_hit_filtered"  # 2D/3D: bounding-box filter + loop
    assert filtered == (world["dim"] in (2, 3))
    compiled = make(world, cls=CompiledObstacleChecker)
    loop = small.segment_first_hit(a, b)
    hit = compiled.segment_first_hit(a, b)
    # the compiled check runs the float loop's formulas in the same order: the same float, not just close
    assert hit == loop or (math.isnan(hit) and math.isnan(loop)), (hit, loop)
    return {
        "float loop": loop,
        "compiled": hit,
        "compiled batched": float(compiled.segments_first_hit(a[None], b[None])[0]),
        "numpy one-segment": ObstacleChecker.segment_first_hit(small, a, b),  # the class method: numpy code
        "big world": big.segment_first_hit(a, b),  # filtered loop (2D/3D) or numpy, by the obstacle count
        "big world numpy": ObstacleChecker.segment_first_hit(big, a, b),
        "batched": float(small.segments_first_hit(a[None], b[None])[0]),
        "big world batched": float(big.segments_first_hit(a[None], b[None])[0]),
    }


@settings(max_examples=400, deadline=None)
@given(world_and_segment())
def test_exact_vs_dense_sampling_and_paths_agree(case: tuple[dict, np.ndarray, np.ndarray]) -> None:
    """Every path (float loop, numpy one-segment, >SCALAR_MAX_OBSTACLES world, batched) is exact and they agree."""
    world, a, b = case
    results = all_paths(world, a, b)
    samples = Samples(world, a, b)
    samples.check_agree(results)
    for name, free in yes_no_paths(world, a, b).items():
        samples.check_free(free, name)
    small = make(world)
    assert small.segment_free(a, b) == (results["float loop"] > 1.0)
    assert small.point_free(a) == bool(small.points_free(a[None])[0]) == ObstacleChecker.point_free(small, a)
    big = make(world, n_dummies=collision.SCALAR_MAX_OBSTACLES + 1)
    for p in (a, b, (a + b) / 2):
        assert big.point_free(p) == bool(big.points_free(p[None])[0]) == ObstacleChecker.point_free(big, p)
    compiled = make(world, cls=CompiledObstacleChecker)
    for p in (a, b, (a + b) / 2):
        assert compiled.point_free(p) == bool(compiled.points_free(p[None])[0]) == small.point_free(p)
        assert compiled.clearance(p) == small.clearance(p)
    assert compiled.segment_free(a, b) == (results["compiled"] > 1.0)


def test_clearance_float_loop_equals_the_kernel_to_the_bit() -> None:
    """The case hypothesis found (a 1-ulp disagreement of ``clearance``): the float loop squared with Python's
    ``x ** 2`` (C ``pow``), which rounds 3.4319676659216787 ** 2 to 11.778402059931897 where the product x * x
    (the kernel's, and numpy's) gives ...896. Both now multiply."""
    world = {"dim": 2, "lo": np.empty((0, 2)), "hi": np.empty((0, 2)),
             "centers": np.array([[0.25, 2.25], [0.0, 0.0]]), "radii": np.array([1.25, 0.0625])}
    p = (np.array([4.5, -1.3789353318433575]) + np.array([1.5, -0.985])) / 2
    small, compiled = make(world), make(world, cls=CompiledObstacleChecker)
    assert compiled.clearance(p) == small.clearance(p) == float(small.clearances(p[None])[0])
    assert compiled.point_free(p) == small.point_free(p)


@settings(max_examples=80, deadline=None)
@given(worlds(min_obstacles=1), st.data())
def test_exact_and_paths_agree_on_aimed_segments(world: dict, data: st.DataObject) -> None:
    """As above, on segments aimed at obstacle centres, so that most are hits."""
    d = world["dim"]
    targets = np.vstack([(world["lo"] + world["hi"]) / 2, world["centers"]])
    target = targets[data.draw(st.integers(0, targets.shape[0] - 1))]
    a = np.array([data.draw(coords) for _ in range(d)])
    b = a + data.draw(st.sampled_from([0.5, 1.0, 2.0, 3.0])) * (target - a)
    samples = Samples(world, a, b)
    samples.check_agree(all_paths(world, a, b))
    for name, free in yes_no_paths(world, a, b).items():
        samples.check_free(free, name)


@settings(max_examples=60, deadline=None)
@given(worlds(), st.data(), st.sampled_from([ObstacleChecker, CompiledObstacleChecker]))
def test_batched_exact_vs_dense_sampling(world: dict, data: st.DataObject, cls: type[ObstacleChecker]) -> None:
    """A batch of several segments at once: each entry exact, same as one-segment queries."""
    segs = [data.draw(segments(world)) for _ in range(data.draw(st.integers(2, 2 * collision.SMALL_BATCH)))]
    A = np.array([s[0] for s in segs])
    B = np.array([s[1] for s in segs])
    chk = make(world, cls=cls)
    hits = chk.segments_first_hit(A, B)
    assert hits.shape == (len(segs),)
    free = chk.segments_free(A, B)  # the float loop up to SMALL_BATCH segments, else separating axes
    assert free.shape == (len(segs),)
    for (a, b), t, ok in zip(segs, hits, free, strict=True):
        samples = Samples(world, a, b)
        samples.check_agree({"batched": float(t), "one-segment": chk.segment_first_hit(a, b)})
        samples.check_free(bool(ok), f"segments_free of {len(segs)}")


# -- touching counts, and edge cases ---------------------------------------------------------------------------
def both_paths(chk: ObstacleChecker, a: list[float], b: list[float]) -> list[float]:
    """First hit by the float loop, the numpy one-segment code, the batched code and a >48-obstacle world."""
    av, bv = np.array(a, float), np.array(b, float)
    d = av.size
    big = ObstacleChecker(
        chk.bounds,
        np.vstack([chk.box_lo, np.full((collision.SCALAR_MAX_OBSTACLES + 1, d), 90.0)]),
        np.vstack([chk.box_hi, np.full((collision.SCALAR_MAX_OBSTACLES + 1, d), 91.0)]),
        chk.ball_centers, chk.ball_radii,
    )
    compiled = compiled_twin(chk)
    ts = [chk.segment_first_hit(av, bv), ObstacleChecker.segment_first_hit(chk, av, bv),
          float(chk.segments_first_hit(av[None], bv[None])[0]), big.segment_first_hit(av, bv),
          compiled.segment_first_hit(av, bv), float(compiled.segments_first_hit(av[None], bv[None])[0]),
          compiled_twin(big).segment_first_hit(av, bv)]
    for c in (chk, big, compiled):  # these cases are exact, so the yes/no answers must match the first hit
        for name, free in yes_no(c, av, bv).items():
            assert free == (ts[0] > 1.0), (name, a, b, ts)
    return ts


UNIT_BOX_2D = ObstacleChecker([[-5, 5], [-5, 5]], [[0.0, 0.0]], [[1.0, 1.0]])
UNIT_BALL_2D = ObstacleChecker([[-5, 5], [-5, 5]], ball_centers=[[0.0, 0.0]], ball_radii=[1.0])


@pytest.mark.parametrize(("a", "b", "expected"), [
    ([-1.0, 0.0], [2.0, 0.0], 1 / 3),  # along the bottom face (y = lo)
    ([0.0, -1.0], [0.0, 2.0], 1 / 3),  # along the left face (x = lo)
    ([0.0, -1.0], [2.0, 1.0], 0.5),  # through the corner (1, 0) only
    ([-1.0, 0.0], [1.0, 2.0], 0.5),  # through the corner (0, 1) only
    ([2.0, 2.0], [0.0, 0.0], 0.5),  # diagonal, entering at the corner (1, 1)
    ([1.0, 1.0], [3.0, 3.0], 0.0),  # starting on the corner (1, 1), leaving
    ([0.5, 1.0], [0.7, 1.0], 0.0),  # lying in the top face from the start
    ([-1.0, 0.5], [0.0, 0.5], 1.0),  # ending on the left face
    ([-1.0, -1.0], [-0.5, 2.0], math.inf),  # clear miss
])
def test_box_touching_counts(a: list[float], b: list[float], expected: float) -> None:
    for t in both_paths(UNIT_BOX_2D, a, b):
        assert t == pytest.approx(expected, abs=1e-12) if math.isfinite(expected) else t == expected


@pytest.mark.parametrize(("a", "b"), [
    ([-1.0, 1.0], [2.0, 1.0]),  # along the top face y = 1 of [0, 1]^2, entering at x = 0 (t = 1/3)
    ([1.0, -1.0], [1.0, 2.0]),  # along the right face x = 1 (t = 1/3)
    ([2.0, 1.0], [-1.0, 1.0]),  # along the top face, the other way (t = 1/3)
])
def test_segment_along_upper_box_face(a: list[float], b: list[float]) -> None:
    """A segment lying in the box's top/right face touches the closed box at t = 1/3."""
    for t in both_paths(UNIT_BOX_2D, a, b):
        assert t == pytest.approx(1 / 3, abs=1e-12)


def test_segment_in_upper_face_plane_3d() -> None:
    """3D: a segment in the top face plane z = 1 of [0, 1]^3 crossing the face diagonally: hit at 1/4."""
    chk = ObstacleChecker(np.tile([-5.0, 5.0], (3, 1)), [[0.0, 0.0, 0.0]], [[1.0, 1.0, 1.0]])
    for t in both_paths(chk, [-0.5, -0.5, 1.0], [1.5, 1.5, 1.0]):
        assert t == pytest.approx(0.25, abs=1e-12)


@pytest.mark.parametrize(("a", "b", "expected"), [
    ([-2.0, 1.0], [2.0, 1.0], 0.5),  # tangent at (0, 1): disc == 0 exactly
    ([1.0, -2.0], [1.0, 2.0], 0.5),  # tangent at (1, 0)
    ([-2.0, 1.0], [0.0, 1.0], 1.0),  # ends on the tangent point
    ([0.0, 1.0], [2.0, 1.0], 0.0),  # starts on the tangent point, leaving
    ([-2.0, 1.0 + 1e-9], [2.0, 1.0 + 1e-9], math.inf),  # just above
    ([0.0, 0.0], [3.0, 0.0], 0.0),  # starts at the centre
    ([-3.0, 0.0], [3.0, 0.0], 1 / 3),  # through the centre
])
def test_ball_touching_counts(a: list[float], b: list[float], expected: float) -> None:
    for t in both_paths(UNIT_BALL_2D, a, b):
        assert t == pytest.approx(expected, abs=1e-12) if math.isfinite(expected) else t == expected


def test_ball_tangent_and_box_edge_graze_3d() -> None:
    ball = ObstacleChecker(np.tile([-5.0, 5.0], (3, 1)), ball_centers=[[0.0, 0.0, 0.0]], ball_radii=[1.0])
    for t in both_paths(ball, [-2.0, 0.0, 1.0], [2.0, 0.0, 1.0]):  # tangent at (0, 0, 1)
        assert t == pytest.approx(0.5, abs=1e-12)
    box = ObstacleChecker(np.tile([-5.0, 5.0], (3, 1)), [[0.0, 0.0, 0.0]], [[1.0, 1.0, 1.0]])
    for t in both_paths(box, [-1.0, 0.5, 1.0], [1.0, 0.5, -1.0]):  # touches the edge x = 0, z = 0 only
        assert t == pytest.approx(0.5, abs=1e-12)
    for t in both_paths(box, [-1.0, 0.5, 1.0 - 1e-9], [1.0, 0.5, -1.0 - 1e-9]):  # passes just outside it
        assert t == math.inf


def test_zero_length_segments() -> None:
    box = UNIT_BOX_2D
    ball = UNIT_BALL_2D
    for chk, p, expected in [
        (box, [0.5, 0.5], 0.0), (box, [1.0, 1.0], 0.0), (box, [1.0, 0.5], 0.0), (box, [0.0, 0.5], 0.0),
        (box, [1.5, 0.5], math.inf), (ball, [0.0, 1.0], 0.0), (ball, [0.6, 0.8], 0.0),
        (ball, [0.0, 1.0 + 1e-12], math.inf), (ball, [0.0, 0.0], 0.0),
    ]:
        for t in both_paths(chk, p, p):
            assert t == expected, (p, t)
        assert chk.point_free(np.array(p, float)) == math.isinf(expected)


@pytest.mark.parametrize("dim", [2, 3])
def test_axis_parallel_segments_on_lower_faces(dim: int) -> None:
    """Segments with zero direction components lying in a lower face plane, or just outside it."""
    chk = ObstacleChecker(np.tile([-5.0, 5.0], (dim, 1)), [np.zeros(dim)], [np.ones(dim)])
    a = np.full(dim, 0.5)
    b = a.copy()
    a[0], b[0] = -1.0, 2.0
    for k in range(1, dim):
        on, off = a.copy(), a.copy()
        on[k] = 0.0
        off[k] = -1e-12
        on_b, off_b = b.copy(), b.copy()
        on_b[k] = 0.0
        off_b[k] = -1e-12
        for t in both_paths(chk, on.tolist(), on_b.tolist()):
            assert t == pytest.approx(1 / 3, abs=1e-12)
        for t in both_paths(chk, off.tolist(), off_b.tolist()):
            assert t == math.inf
        # fully axis-aligned: only axis 0 moves, through the interior
        for t in both_paths(chk, a.tolist(), b.tolist()):
            assert t == pytest.approx(1 / 3, abs=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_tiny_segment_toward_ball_does_not_crash(dim: int) -> None:
    """|b - a| = 1e-170 > 0 but |b - a|^2 underflows to 0; bq < 0 and disc == 0 then reach t = x / 0.0.

    Expected inf (the ball is 0.25 away) on every path, not a ZeroDivisionError.
    """
    chk = ObstacleChecker(np.tile([-1.0, 1.0], (dim, 1)), ball_centers=[[0.0, 0.5, 0.0][:dim]], ball_radii=[0.25])
    a, b = np.zeros(dim), np.zeros(dim)
    b[1] = 1e-170
    assert ObstacleChecker.segment_first_hit(chk, a, b) == math.inf
    assert chk.segments_first_hit(a[None], b[None])[0] == math.inf
    assert chk.segment_first_hit(a, b) == math.inf


def test_segment_ending_exactly_on_sphere() -> None:
    """b = (0, -2.75) lies exactly on the circle |p - (0, -3)| = 0.25 (its entry root rounds to 1 + 2e-16): t = 1."""
    chk = ObstacleChecker([[-6, 6], [-6, 6]], ball_centers=[[0.0, -3.0]], ball_radii=[0.25])
    a, b = np.array([0.25, -0.03833916]), np.array([0.0, -2.75])
    assert not chk.point_free(b)  # b itself is (correctly) not free
    for t in both_paths(chk, a.tolist(), b.tolist()):
        assert t == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("cls", [ObstacleChecker, CompiledObstacleChecker])
def test_no_obstacles(cls: type[ObstacleChecker]) -> None:
    for d in (2, 3, 4):
        chk = cls(np.tile([-1.0, 1.0], (d, 1)))
        a, b = np.full(d, -0.5), np.full(d, 0.5)
        assert chk.segment_first_hit(a, b) == math.inf
        assert chk.segment_free(a, b)
        assert chk.segments_first_hit(np.stack([a, b]), np.stack([b, a])).tolist() == [math.inf, math.inf]
        assert chk.point_free(a)
        assert chk.points_free(np.stack([a, b, np.full(d, 2.0)])).tolist() == [True, True, False]
        np.testing.assert_array_equal(chk.clearances(np.stack([a, b])), [np.inf, np.inf])
        assert chk.segments_first_hit(np.empty((0, d)), np.empty((0, d))).shape == (0,)


@pytest.mark.parametrize("chk", [UNIT_BOX_2D, compiled_twin(UNIT_BOX_2D)])
def test_points_outside_bounds_are_not_free(chk: ObstacleChecker) -> None:
    pts = np.array([[5.0, 5.0], [-5.0, 0.0], [5.0 + 1e-12, 0.0], [0.0, -5.1], [2.0, 2.0]])
    np.testing.assert_array_equal(chk.points_free(pts), [True, True, False, False, True])
    assert [chk.point_free(p) for p in pts] == [True, True, False, False, True]


@settings(max_examples=50, deadline=None)
@given(world_and_segment(dims=(4,), max_boxes=3, max_balls=2))
def test_four_dimensional_numpy_path(case: tuple[dict, np.ndarray, np.ndarray]) -> None:
    """d = 4 always takes the numpy one-segment path; it must agree with the batch, the compiled check (its
    loops run over any number of axes) and the sampling."""
    world, a, b = case
    chk = make(world)
    compiled = make(world, cls=CompiledObstacleChecker)
    Samples(world, a, b).check_agree({"one-segment": chk.segment_first_hit(a, b),
                                      "batched": float(chk.segments_first_hit(a[None], b[None])[0]),
                                      "compiled": compiled.segment_first_hit(a, b)})
    assert compiled.point_free(a) == chk.point_free(a)


def test_protocol() -> None:
    assert isinstance(UNIT_BOX_2D, CollisionChecker)
    assert UNIT_BOX_2D.dim == 2


# -- clearances ----------------------------------------------------------------------------------------------
@settings(max_examples=50, deadline=None)
@given(worlds(), st.integers(0, 2**32 - 1), st.sampled_from([ObstacleChecker, CompiledObstacleChecker]))
def test_clearances_brute_force(world: dict, seed: int, cls: type[ObstacleChecker]) -> None:
    rng = np.random.default_rng(seed)
    d = world["dim"]
    pts = rng.uniform(-BOUND, BOUND, size=(64, d))
    chk = make(world, cls=cls)
    got = chk.clearances(pts)
    assert got.shape == (64,)
    expected = np.array([distance_to_obstacles(p, world["lo"], world["hi"], world["centers"], world["radii"])
                         for p in pts])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    # clearance is 0 exactly where the point is in an obstacle
    inside = inside_any(pts, world["lo"], world["hi"], world["centers"], world["radii"])
    np.testing.assert_array_equal(got == 0.0, inside)
    # any segment from p shorter than its clearance is free
    finite = np.isfinite(got) & (got > 0)
    dirs = rng.normal(size=(64, d))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    ends = pts + dirs * (0.999 * np.where(finite, got, 0.0))[:, None]
    hits = chk.segments_first_hit(pts[finite], ends[finite])
    assert np.all(np.isinf(hits))
