"""The in-cycle profile: its figures are consistent with the stages they are part of, and the
wrapped functions are the originals again afterwards."""

from __future__ import annotations

import importlib

import pytest

from planner.utility import solver_info
from workbench.bench.cycle_profile import TIMED_FUNCTIONS, main, profile_cycle

pytestmark = pytest.mark.skipif(
    solver_info()["numba"] is None, reason="numba is not installed (the fast extra)"
)

PART_OF = {
    "map_layers": "map",
    "rollout_offsets": "window",
    "first_blocked_distances": "admissibility",
    "solve_grid": "utility",
    "seen_cells": "utility",
}
"""Functions that run inside one timed stage: never longer than it, in the same cycle."""


@pytest.mark.parametrize("evaluator", ["dwa", "dcef"])
def test_functions_fit_in_their_stages_and_are_unwrapped_after(evaluator):
    before = {name: getattr(importlib.import_module(m), name) for m, name in TIMED_FUNCTIONS}
    result = profile_cycle(evaluator, "corridor", cycles=20)
    after = {name: getattr(importlib.import_module(m), name) for m, name in TIMED_FUNCTIONS}
    assert after == before
    stages, functions = result["stages"], result["functions"]
    assert set(stages) >= {"map", "window", "admissibility", "total"}
    for name, stage in PART_OF.items():
        if name in functions and functions[name][2] == 1:  # (DWA measures its arcs twice)
            # The cycle with the stage's minimum holds one sample of the function, so the
            # function's minimum can be no larger.
            assert functions[name][0] <= stages[stage][0]
    assert ("solve_grid" in functions) == (evaluator == "dcef")  # DWA has no utility
    for lo, med, *_ in (*stages.values(), *functions.values()):
        assert 0 < lo <= med


def test_bad_arguments_are_one_line_errors(capsys):
    for argv in (["--evaluator", "nope"], ["--scene", "attic"], ["--cycles", "0"]):
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("cycle_profile: ") and "\n" not in err
