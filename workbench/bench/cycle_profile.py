"""Where one planner cycle's time goes, function by function, measured inside the cycle.

``lap perf`` times whole cycles and their stages. This module also times the compiled kernels'
entry points and the untimed rest, *inside* ``LocalPlanner.step``: in a bare loop of one
function the caches stay warm and everything looks 1.3-2x cheaper than it is between the
other stages. Each function is wrapped with a timer for the run (the wrapper costs about half
a microsecond a call, so the figures are slightly high); the minimum over the cycles is what
the code costs, the median what it costs on this machine at this load.

    python -m workbench.bench.cycle_profile                    # dcef on the clutter scene
    python -m workbench.bench.cycle_profile --evaluator def2d --scene open_room --cycles 1000

Microseconds. The figures are measured, never asserted; docs/performance.md quotes them.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np

__all__ = ["TIMED_FUNCTIONS", "profile_cycle"]

TIMED_FUNCTIONS = (
    ("planner.map_kernels", "map_layers"),
    ("planner.map_kernels", "seen_cells"),
    ("planner.map_kernels", "first_blocked_distances"),
    ("planner.map_kernels", "point_distances"),
    ("planner.arc_kernels", "rollout_offsets"),
    ("planner.bucket_dijkstra", "solve_grid"),
    ("planner.bucket_dijkstra", "solve_lattice"),
    ("planner.bucket_dijkstra", "move_penalty"),
    ("planner.lookup_kernels", "stencil_cells"),
    ("planner.lookup_kernels", "sample_cost"),
    ("planner.lookup_kernels", "sample_cost_3d"),
    ("planner.lookup_kernels", "distance_to_polyline"),
    ("planner.lookup_kernels", "policy_path"),
)
"""(module, function): the compiled paths' entry points, each timed where the cycle calls it."""

WARMUP_CYCLES = 30
"""Cycles run before timing (the kernels' first calls load them)."""


def profile_cycle(evaluator: str = "dcef", scene: str = "clutter", cycles: int = 600) -> dict:
    """``{"stages": {stage: (min_us, median_us)}, "functions": {name: (min_us, median_us,
    calls per cycle)}}`` over ``cycles`` cycles of ``evaluator`` on the perf ``scene``
    (:func:`workbench.bench.sim_perf.perf_scenes`); the functions are wrapped only for the run."""
    import importlib

    from planner.controller import LocalPlanner
    from planner.monitor import ignore_control_rate
    from workbench.bench.sim_perf import perf_scenes

    scenes = perf_scenes()
    if scene not in scenes:
        raise ValueError(f"unknown perf scene {scene!r}; valid: {', '.join(scenes)}")
    if cycles < 1:
        raise ValueError(f"cycles must be at least 1, got {cycles}")
    s = scenes[scene]
    samples: dict[str, list[float]] = defaultdict(list)
    timing = [False]
    originals = []

    def wrap(module, name):
        function = getattr(module, name)

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            out = function(*args, **kwargs)
            if timing[0]:
                samples[name].append(time.perf_counter() - t0)
            return out

        originals.append((module, name, function))
        setattr(module, name, timed)

    for module_name, name in TIMED_FUNCTIONS:
        module = importlib.import_module(module_name)
        if hasattr(module, name):
            wrap(module, name)
    stages: dict[str, list[float]] = defaultdict(list)
    try:
        with ignore_control_rate():
            planner = LocalPlanner(evaluator=evaluator)
            args = (s.scan, s.pose, s.velocity, s.goal_xy)
            for _ in range(WARMUP_CYCLES):
                planner.step(*args)
            timing[0] = True
            for _ in range(cycles):
                decision = planner.step(*args)
                for stage, ms in decision.timings_ms.items():
                    stages[stage].append(1e-3 * ms)
    finally:
        for module, name, function in originals:
            setattr(module, name, function)

    def us(values):
        return (1e6 * float(np.min(values)), 1e6 * float(np.median(values)))

    return {
        "stages": {stage: us(v) for stage, v in stages.items()},
        "functions": {
            name: (*us(np.reshape(v, (cycles, -1)).sum(axis=1)), len(v) // cycles)
            for name, v in samples.items()
            if len(v) % cycles == 0 and v
        },
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m workbench.bench.cycle_profile", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--evaluator", default="dcef")
    parser.add_argument("--scene", default="clutter")
    parser.add_argument("--cycles", type=int, default=600)
    args = parser.parse_args(argv)
    try:
        result = profile_cycle(args.evaluator, args.scene, args.cycles)
    except ValueError as exc:
        parser.exit(2, f"cycle_profile: {exc}\n")
    print(f"{args.evaluator} on {args.scene}, {args.cycles} cycles, microseconds (min / median)")
    for stage, (lo, med) in result["stages"].items():
        print(f"  stage {stage:<14} {lo:8.1f} / {med:8.1f}")
    for name, (lo, med, calls) in result["functions"].items():
        print(f"  {name:<26} {lo:8.1f} / {med:8.1f}   ({calls} call{'s' * (calls != 1)} a cycle)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
