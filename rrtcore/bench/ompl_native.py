"""OMPL's C++ planners with a compiled validity checker: the peer of ``sapling bench --vs ompl-native``.

The Python peer (:mod:`.ompl_peer`) calls back into Python for every state OMPL checks, so it shows
OMPL slower than it is. This peer builds ``native/ompl_peer.cpp`` (ours, in this package) against
Debian's ``libompl-dev`` with the system C++ compiler, once per machine (the binary is cached under
``$XDG_CACHE_HOME/sapling/ompl_native/``, keyed by the source and the compiler command), and runs it on
the same problem: the same inflated boxes and balls, a point validity check in C++, OMPL's motion
validation at ``resolution`` x the space's maximum extent (default 0.001, ten times finer than OMPL's
default), the same range, goal bias, goal region and seeds (OMPL seed = seed + 1). Its returned paths
are exact-checked by the caller with rrtcore's checker (a motion validated by sampling may still clip
an inflated corner by less than the resolution).

Without ``libompl-dev`` or a compiler, :func:`native_unavailable` says what to install.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import PlannerError
from ..problem import Problem
from ..result import path_length
from .ompl_peer import OMPL_PLANNERS, OmplTrial

__all__ = ["DEFAULT_RESOLUTION", "INSTALL_HINT", "build_native", "native_unavailable", "run_native"]

#: Motion validation resolution, as a fraction of the space's maximum extent (OMPL's default is 0.01).
DEFAULT_RESOLUTION = 0.001
INSTALL_HINT = "install Debian's OMPL headers and a C++ compiler: apt-get install -y libompl-dev g++"
_PLANNERS = {**OMPL_PLANNERS, "bit_star": "BITstar"}
_OPTIMISING = {"RRTstar", "InformedRRTstar", "BITstar"}


def _compiler() -> str | None:
    for name in (os.environ.get("CXX", ""), "g++", "c++", "clang++"):
        if name and shutil.which(name):
            return name
    return None


def _ompl_flags() -> list[str] | None:
    """Compiler and linker flags for OMPL (pkg-config's, or Debian's paths), or None when it is absent."""
    if shutil.which("pkg-config"):
        out = subprocess.run(["pkg-config", "--cflags", "--libs", "ompl"], check=False, capture_output=True,
                             text=True)
        if out.returncode == 0:
            # Debian's ompl.pc lists boost libraries by full path and one broken -L; libompl links them itself
            return [f for f in out.stdout.split() if f.startswith(("-I", "-l", "-std")) and "NOTFOUND" not in f]
    for inc in sorted(Path("/usr/include").glob("ompl-*")):
        if (inc / "ompl" / "geometric" / "SimpleSetup.h").exists():
            return [f"-I{inc}", "-I/usr/include/eigen3", "-lompl"]
    return None


def native_unavailable() -> str | None:
    """Why the native peer cannot be built here (None when it can), naming what to install."""
    missing = []
    if _compiler() is None:
        missing.append("a C++ compiler")
    if _ompl_flags() is None:
        missing.append("OMPL's C++ headers and library")
    if not missing:
        return None
    return f"the native OMPL peer needs {' and '.join(missing)}; {INSTALL_HINT}"


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "sapling" / "ompl_native"


def build_native() -> Path:
    """The peer's executable, compiled on first use (about 10 s) and cached; PlannerError when it cannot be."""
    reason = native_unavailable()
    if reason is not None:
        raise PlannerError(reason)
    source = resources.files("rrtcore.bench").joinpath("native/ompl_peer.cpp").read_bytes()
    flags = _ompl_flags() or []
    cxx = _compiler() or "g++"
    std = [] if any(f.startswith("-std") for f in flags) else ["-std=c++17"]
    # C++17 for structured bindings; pkg-config may ask for C++14: the later flag wins
    cmd_flags = ["-O2", *std, *[f for f in flags if not f.startswith("-l")], "-std=c++17"]
    libs = [f for f in flags if f.startswith("-l")] or ["-lompl"]
    key = hashlib.sha256(source + " ".join([cxx, *cmd_flags, *libs]).encode()).hexdigest()[:16]
    exe = _cache_dir() / key / "ompl_peer"
    if exe.exists():
        return exe
    exe.parent.mkdir(parents=True, exist_ok=True)
    src = exe.parent / "ompl_peer.cpp"
    src.write_bytes(source)
    tmp = exe.with_suffix(".tmp")
    out = subprocess.run([cxx, *cmd_flags, str(src), "-o", str(tmp), *libs], check=False, capture_output=True,
                         text=True)
    if out.returncode != 0:
        raise PlannerError(f"building the native OMPL peer failed ({cxx} exit {out.returncode}): "
                           f"{out.stderr.strip()[-800:]}")
    tmp.replace(exe)
    return exe


def _problem_text(problem: Problem) -> str:
    chk = problem.checker
    d = problem.dim

    def nums(values: np.ndarray) -> str:
        return " ".join(repr(float(v)) for v in np.asarray(values, dtype=float).ravel())

    lo = np.asarray(chk.box_lo, dtype=float).reshape(-1, d)  # type: ignore[attr-defined]
    hi = np.asarray(chk.box_hi, dtype=float).reshape(-1, d)  # type: ignore[attr-defined]
    centres = np.asarray(chk.ball_centers, dtype=float).reshape(-1, d)  # type: ignore[attr-defined]
    radii = np.asarray(chk.ball_radii, dtype=float).reshape(-1)  # type: ignore[attr-defined]
    lines = [str(d), nums(problem.bounds), nums(problem.start), nums(problem.goal), repr(float(problem.goal_tolerance)),
             str(lo.shape[0]), *(nums(np.concatenate([a, b])) for a, b in zip(lo, hi, strict=True)),
             str(radii.shape[0]), *(nums(np.append(c, r)) for c, r in zip(centres, radii, strict=True))]
    return "\n".join(lines) + "\n"


def run_native(problem: Problem, planner: str, *, seeds: range, step: float, goal_bias: float = 0.05,
               time_limit: float = 5.0, max_nodes: int | None = None, resolution: float = DEFAULT_RESOLUTION,
               record_cost_curve: bool = False) -> list[OmplTrial]:
    """Run the native peer of ``planner`` (an rrtcore planner name) once per seed; one OmplTrial each.

    The problem's checker must be an ObstacleChecker (its inflated boxes and balls are sent to the peer).
    Times are measured inside the peer around ``solve()`` (``setup()`` excluded), as the Python peer does.
    """
    if planner not in _PLANNERS:
        raise PlannerError(f"no native OMPL peer for planner {planner!r}; valid choices: {', '.join(_PLANNERS)}")
    if not hasattr(problem.checker, "box_lo"):
        raise PlannerError("the native OMPL peer needs a problem whose checker is an ObstacleChecker")
    name = _PLANNERS[planner]
    exe = build_native()
    text = _problem_text(problem) + (f"{name} {float(step)!r} {float(goal_bias)!r} {float(time_limit)!r} "
                                     f"{float(resolution)!r} {int(max_nodes or 0)} {len(seeds)} {seeds.start} "
                                     f"{int(record_cost_curve)}\n")
    out = subprocess.run([str(exe)], check=False, input=text, capture_output=True, text=True)
    if out.returncode != 0:
        raise PlannerError(f"the native OMPL peer failed (exit {out.returncode}): {out.stderr.strip()[-500:]}")
    lines = out.stdout.split("\n")
    trials = []
    d = problem.dim
    for head, curve in zip(lines[0::2], lines[1::2], strict=False):
        f = head.split()
        if not f or f[0] != "trial":
            continue
        exact = f[2] == "1"
        t_first, elapsed, vertices, npts = float(f[3]), float(f[4]), int(f[5]), int(f[6])
        path = np.array([float(v) for v in f[7:7 + npts * d]]).reshape(npts, d)
        c = curve.split()
        pairs = [float(v) for v in c[2:]]
        trials.append(OmplTrial(success=exact, exact=exact, time_s=t_first if exact else None, elapsed_s=elapsed,
                                path=path, path_length=path_length(path), nodes=vertices,
                                cost_curve=tuple(zip(pairs[0::2], pairs[1::2], strict=True)),
                                status="Exact solution" if exact else "no exact solution"))
    if len(trials) != len(seeds):
        raise PlannerError(f"the native OMPL peer returned {len(trials)} trials for {len(seeds)} seeds")
    return trials
