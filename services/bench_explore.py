"""Exploration side by side: every assigner on the same worlds and seeds, one table and one plot.

    python -m services.bench_explore [--worlds default,office] [--seeds 5] [--first-seed 0]
        [--assigners revenue,umari,nearest] [--robots 1,2,3] [--coordination fleet,none] [--movers N] [--doors]
        [--out recordings/bench-explore] [--speed max] [--pace-lead S]

With ``--robots``, every assigner runs with each fleet size (and, for more than one robot, each
``--coordination``: the fleet assigner and the uncoordinated baseline), and the table adds the fleet's ratios:
T95 of N robots over one robot's, and of the fleet assigner over the uncoordinated robots (the issue's targets:
2 robots <= 0.6x, 3 robots <= 0.45x, coordinated <= 0.85x), and the Dynamic RRT repairs: their median time over
the fresh plans' and the share of blocked requests repaired without a fresh plan (<= 30%, >= 80%).

Each run is a real ``sapling explore`` (the whole stack through the supervisor, on its own free port).
It prints one line per run and then, per world and assigner, medians over the seeds of: final coverage,
t90 and t95 (sim time), sim and wall time, distance, goals, failed plans and collisions, and how much
sooner ``revenue`` reaches 95% than each baseline (the issue's goal: >= 15%). It writes ``summary.json``
(every run's figures) and ``coverage.png`` (coverage against sim time, every run) under ``--out``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import subprocess
import sys
import time
from pathlib import Path
from statistics import median

from .bus import free_tcp_endpoint
from .bus.node import DEFAULT_PACE_LEAD_S

__all__ = ["main", "run_one", "summarise"]

FIELDS = ("final_coverage", "t90_s", "t95_s", "sim_time_s", "wall_time_s", "distance_m", "goals_reached",
          "plan_failures", "collisions", "robot_robot_collisions", "mover_collisions", "plan_repairs",
          "repair_requests", "repair_time_median_s", "fresh_plan_time_median_s")


def label(run: dict) -> str:
    """How a run's fleet was set up: ``"1"``, ``"2 fleet"``, ``"3 none"``, ...: the table's rows per assigner."""
    n = run.get("robots_n") or len(run.get("robots") or [None])
    return f"{n}" if n == 1 else f"{n} {run.get('coordination', 'fleet')}"


def run_one(world: str, assigner: str, seed: int, out: Path, speed: str, max_sim_time: float,
            pace_lead: float = DEFAULT_PACE_LEAD_S, min_gain: float | None = None, robots: int = 1,
            coordination: str = "fleet", movers: int = 0, doors: bool = False) -> dict:
    """One ``sapling explore`` run; its JSON figures (with ``"error"`` set when it did not produce them)."""
    fleet = "" if robots == 1 else f"-r{robots}{'' if coordination == 'fleet' else '-' + coordination}"
    run_dir = out / f"{world}-{assigner}{fleet}-{seed}"
    json_path = run_dir / "explore.json"
    cmd = [sys.executable, "-m", "services.cli", "explore", "--world", world, "--assigner", assigner, "--seed",
           str(seed), "--speed", speed, "--max-sim-time", f"{max_sim_time:g}", "--pace-lead", f"{pace_lead:g}",
           "--record", str(run_dir), "--json", str(json_path), "--endpoint", free_tcp_endpoint(),
           "--robots", str(robots), "--coordination", coordination, "--movers", str(movers)]
    if doors:
        cmd.append("--doors")
    if min_gain is not None:
        cmd += ["--min-gain", f"{min_gain:g}"]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "explore.out").write_text(proc.stdout + proc.stderr)  # the run's console, kept for tracing
    setup = {"robots_n": robots, "coordination": coordination if robots > 1 else "none", "movers": movers,
             "doors": doors}
    if not json_path.exists():
        tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-5:])
        return {"world": world, "assigner": assigner, "seed": seed, "error": f"exit {proc.returncode}: {tail}",
                "wall_time_s": time.monotonic() - t0, **setup}
    return json.loads(json_path.read_text()) | {"exit_code": proc.returncode, **setup}


def _longest_cycle(run: dict) -> float:
    """The most sim time between two decision cycles of a run [s]: about 1 when the explorer paced the sim the
    whole run; more where the sim ran on without it."""
    t = [c[0] for c in run.get("coverage_curve") or []]
    return max((b - a for a, b in itertools.pairwise(t)), default=0.0)


def _med(values: list) -> float | None:
    v = [x for x in values if x is not None]
    return median(v) if len(v) == len(values) and v else None


def summarise(runs: list[dict]) -> list[dict]:
    """Medians per (world, assigner, fleet); a t95 median is None when any run never reached 95%. Repairs: the
    share of blocked requests repaired without a fresh plan, over all runs."""
    rows = []
    for world in dict.fromkeys(r["world"] for r in runs):
        for assigner in dict.fromkeys(r["assigner"] for r in runs):
            for fleet in dict.fromkeys(label(r) for r in runs):
                mine = [r for r in runs if r["world"] == world and r["assigner"] == assigner and label(r) == fleet
                        and "error" not in r]
                if not mine:
                    continue
                row = {"world": world, "assigner": assigner, "fleet": fleet, "runs": len(mine)}
                for f in FIELDS:
                    row[f] = _med([r.get(f) for r in mine])
                row["reached_95"] = sum(r.get("t95_s") is not None for r in mine)
                asked = sum(r.get("repair_requests") or 0 for r in mine)
                row["repaired_share"] = (sum(r.get("plan_repairs") or 0 for r in mine) / asked) if asked else None
                rows.append(row)
    return rows


def _fmt(v: object, nd: int = 1) -> str:
    return "-" if v is None else (f"{v:.{nd}f}" if isinstance(v, float) else str(v))


def _print_table(rows: list[dict]) -> None:
    print(f"\n{'world':<12}{'assigner':<10}{'robots':<9}{'runs':>5}{'cov':>7}{'t90 s':>8}{'t95 s':>8}{'95% in':>7}"
          f"{'sim s':>8}{'wall s':>8}{'dist m':>8}{'goals':>6}{'plan fail':>10}{'coll':>6}{'r-r':>5}{'mover':>6}"
          f"{'repair ms':>10}{'fresh ms':>9}{'repaired':>9}")
    for r in rows:
        print(f"{r['world']:<12}{r['assigner']:<10}{r['fleet']:<9}{r['runs']:>5}{_fmt(r['final_coverage'], 3):>7}"
              f"{_fmt(r['t90_s']):>8}{_fmt(r['t95_s']):>8}{r['reached_95']:>7}{_fmt(r['sim_time_s']):>8}"
              f"{_fmt(r['wall_time_s']):>8}{_fmt(r['distance_m']):>8}{_fmt(r['goals_reached'], 0):>6}"
              f"{_fmt(r['plan_failures'], 0):>10}{_fmt(r['collisions'], 0):>6}"
              f"{_fmt(r['robot_robot_collisions'], 0):>5}{_fmt(r['mover_collisions'], 0):>6}"
              f"{_fmt(_ms(r['repair_time_median_s'])):>10}{_fmt(_ms(r['fresh_plan_time_median_s'])):>9}"
              f"{_fmt(r['repaired_share'], 2):>9}")
    _print_fleet_ratios(rows)
    for world in dict.fromkeys(r["world"] for r in rows):
        by = {r["assigner"]: r for r in rows if r["world"] == world and r["fleet"] == "1"}
        ours = by.get("revenue", {}).get("t95_s")
        for base in ("umari", "nearest"):
            theirs = by.get(base, {}).get("t95_s")
            if ours is not None and theirs:
                print(f"{world}: revenue reaches 95% in {100 * (1 - ours / theirs):.0f}% less sim time than {base} "
                      f"(median {ours:.0f} s vs {theirs:.0f} s; goal >= 15%)")
            elif base in by:
                print(f"{world}: revenue vs {base}: no comparison (a median t95 is missing: some run never reached "
                      f"95%)")


def _ms(v: float | None) -> float | None:
    return None if v is None else 1e3 * v


def _print_fleet_ratios(rows: list[dict]) -> None:
    """T95 of N robots over one robot's, of the fleet assigner over the uncoordinated robots, and the repairs."""
    for r in rows:
        if r["fleet"] == "1":
            continue
        n, how = r["fleet"].split()
        same = {x["fleet"]: x for x in rows if x["world"] == r["world"] and x["assigner"] == r["assigner"]}
        one, base = same.get("1", {}).get("t95_s"), same.get(f"{n} none", {}).get("t95_s")
        ours = r["t95_s"]
        parts = []
        if ours is not None and one:
            target = {"2": 0.6, "3": 0.45}.get(n)
            parts.append(f"t95 {ours / one:.2f}x one robot's" + (f" (target <= {target:g}x)" if target else ""))
        if how == "fleet" and ours is not None and base:
            parts.append(f"{ours / base:.2f}x the uncoordinated robots' (target <= 0.85x)")
        rep, fresh = r.get("repair_time_median_s"), r.get("fresh_plan_time_median_s")
        if rep is not None and fresh:
            parts.append(f"repairs {rep / fresh:.2f}x a fresh plan's time (target <= 0.3x)")
        if r.get("repaired_share") is not None:
            parts.append(f"{100 * r['repaired_share']:.0f}% of blocked requests repaired (target >= 80%)")
        if parts:
            print(f"{r['world']} {r['assigner']} {n} robots {how}: " + "; ".join(parts))


def _plot(runs: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    worlds = list(dict.fromkeys(r["world"] for r in runs))
    fig, axes = plt.subplots(1, len(worlds), figsize=(6 * len(worlds), 4.2), squeeze=False)
    colours = {"revenue": "tab:green", "umari": "tab:blue", "nearest": "tab:orange"}
    fleets = len({label(r) for r in runs}) > 1
    styles = {"1": "-", "2 fleet": "--", "2 none": ":", "3 fleet": "-.", "3 none": (0, (1, 3))}
    for ax, world in zip(axes[0], worlds, strict=True):
        seen = set()
        for r in runs:
            if r["world"] != world or "coverage_curve" not in r:
                continue
            t, c = zip(*r["coverage_curve"], strict=True) if r["coverage_curve"] else ((), ())
            name = f"{r['assigner']}, {label(r)} robot(s)" if fleets else r["assigner"]
            legend = name if name not in seen else None
            seen.add(name)
            ax.plot(t, c, color=colours.get(r["assigner"], "grey"), alpha=0.7, lw=1.2, label=legend,
                    ls=styles.get(label(r), "-"))
        ax.axhline(0.95, color="k", lw=0.6, ls="--")
        ax.set_title(f"{world}: coverage against sim time")
        ax.set_xlabel("sim time [s]")
        ax.set_ylabel("coverage")
        ax.set_ylim(0, 1.02)
        ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _merge(paths: list[Path], out: Path) -> int:
    runs = []
    for path in paths:
        try:
            runs += json.loads(path.read_text())["runs"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            print(f"bench_explore: cannot read the runs of {path}: {exc}", file=sys.stderr)
            return 2
    keys = [(r.get("world"), r.get("assigner"), label(r), r.get("seed")) for r in runs]
    dup = next((k for k in keys if keys.count(k) > 1), None)
    if dup is not None:
        print(f"bench_explore: world {dup[0]}, assigner {dup[1]}, robots {dup[2]}, seed {dup[3]} is in more than one "
              "summary", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    _report(runs, out, f"merged {len(runs)} runs from {len(paths)} summaries; ")
    return 0


def _write_summary(runs: list[dict], out: Path) -> list[dict]:
    rows = summarise(runs)
    (out / "summary.json").write_text(json.dumps({"runs": runs, "rows": rows}, indent=1))
    return rows


def _report(runs: list[dict], out: Path, lead: str = "") -> None:
    """summary.json, the table and coverage.png of ``runs`` under ``out``."""
    _print_table(_write_summary(runs, out))
    _plot(runs, out / "coverage.png")
    print(f"\n{lead}wrote {out / 'summary.json'} and {out / 'coverage.png'}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.bench_explore", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--worlds", default="default,office", help="comma-separated worlds (default default,office)")
    p.add_argument("--assigners", default="revenue,umari,nearest", help="comma-separated assigners")
    p.add_argument("--seeds", type=int, default=5, help="seeds per world and assigner (default 5)")
    p.add_argument("--first-seed", type=int, default=0,
                   help="the first seed (default 0): --first-seed 10 --seeds 10 runs seeds 10..19, to extend a bench")
    p.add_argument("--speed", default="max", help="sim speed (default max)")
    p.add_argument("--max-sim-time", type=float, default=900.0, help="sim-time cap per run [s] (default 900)")
    p.add_argument("--pace-lead", type=float, default=DEFAULT_PACE_LEAD_S,
                   help=f"sapling explore's --pace-lead (default {DEFAULT_PACE_LEAD_S:g}: lock-step)")
    p.add_argument("--min-gain", type=float, default=None, metavar="M2",
                   help="sapling explore's --min-gain (default: its default)")
    p.add_argument("--robots", default="1", metavar="N,N,...",
                   help="fleet sizes to run (default 1); e.g. 1,2,3 for the fleet's speed-up")
    p.add_argument("--coordination", default="fleet,none", metavar="fleet,none",
                   help="for more than one robot: the fleet assigner, the uncoordinated baseline, or both (default)")
    p.add_argument("--movers", type=int, default=0, help="people walking in every run (default 0)")
    p.add_argument("--doors", action="store_true", help="doors close and open in every run")
    p.add_argument("--out", type=Path, default=Path("recordings") / "bench-explore", help="where runs are written")
    p.add_argument("--merge", type=Path, nargs="+", metavar="SUMMARY", default=None,
                   help="run nothing: print the table of the runs in these summary.json files together (benches of "
                        "other seeds) and write the merged summary.json and coverage.png under --out")
    args = p.parse_args(argv)
    if args.merge:
        return _merge(args.merge, args.out)
    worlds = [w for w in args.worlds.split(",") if w]
    assigners = [a for a in args.assigners.split(",") if a]
    bad = [a for a in assigners if a not in ("revenue", "umari", "nearest")]
    if bad:
        p.error(f"unknown assigner {bad[0]!r}; choose from revenue, umari, nearest")
    try:
        sizes = [int(n) for n in args.robots.split(",") if n]
    except ValueError:
        p.error(f"--robots must be numbers, e.g. 1,2,3; got {args.robots!r}")
    hows = [c for c in args.coordination.split(",") if c]
    if not sizes or any(n < 1 for n in sizes) or any(c not in ("fleet", "none") for c in hows) or not hows:
        p.error("--robots needs fleet sizes >= 1 and --coordination fleet and/or none")
    fleets = [(n, c) for n in sizes for c in (hows if n > 1 else ["fleet"])]
    args.out.mkdir(parents=True, exist_ok=True)
    # the kernels compile into numba's cache first: a fresh clone's first run compiled them in its first decision
    # cycle, while its sim ran on (60 s of sim time with the robot standing at the start, on campus)
    subprocess.run([sys.executable, "-m", "rrtcore.kernels.warm", "--quiet"], check=False)
    runs = []
    total = len(worlds) * len(assigners) * args.seeds * len(fleets)
    for world in worlds:
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            for assigner, (n, how) in itertools.product(assigners, fleets):
                r = run_one(world, assigner, seed, args.out, args.speed, args.max_sim_time, args.pace_lead,
                            args.min_gain, n, how, args.movers, args.doors)
                runs.append(r)
                what = f"{world} {assigner} {label(r)} seed {seed}"
                if "error" in r:
                    print(f"[{len(runs)}/{total}] {what}: FAILED {r['error']}", flush=True)
                else:
                    print(f"[{len(runs)}/{total}] {what}: coverage {r['final_coverage']:.3f}, "
                          f"t95 {_fmt(r['t95_s'])} s, {r['sim_time_s']:.0f} s sim / {r['wall_time_s']:.0f} s wall, "
                          f"plan failures {r['plan_failures']}, collisions {r['collisions']} (robots "
                          f"{r.get('robot_robot_collisions')}, movers {r.get('mover_collisions')}), longest cycle "
                          f"{_longest_cycle(r):.1f} s; {r['done_reason']}"
                          + (f" (exit code {r['exit_code']}: see explore.out)" if r.get("exit_code") else ""),
                          flush=True)
                _write_summary(runs, args.out)  # after every run: a bench cut short keeps what it measured
    _report(runs, args.out)
    return 0 if all("error" not in r for r in runs) else 1


if __name__ == "__main__":
    raise SystemExit(main())
