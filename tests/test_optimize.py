"""Design optimization (finray_rs.optimize, `finray optimize`)."""

import math

import pytest

import finray_rs as fr
from finray_rs.cli import main
from finray_rs.optimize import evaluate_tradeoff, optimize_grid, pareto_front

GRID = {"n_crossbeams": [3, 4], "inclination": [math.radians(-10), math.radians(10)], "h_ribs": [0.0008, 0.001]}


def test_evaluation_matches_direct_solves():
    r = evaluate_tradeoff({"n_crossbeams": 3, "h_ribs": 0.0008}, node=2, force=0.4, elems_per_segment=4)
    f = fr.FinRay(n_crossbeams=3, h={"contact": 0.001, "back": 0.001, "ribs": 0.0008}, elems_per_segment=4)
    assert r["compliance"] == f.solve(2, 0.4).displacement(f.node(2)) / 0.4
    allow = [f.max_allowable_force(i).force for i in (1, 2, 3)]
    assert r["allowable"] == min(allow)
    assert r["allowable_node"] == 1 + allow.index(min(allow))


def test_optimum_is_the_most_compliant_feasible_design():
    bound = 1.5
    res = optimize_grid(bound, GRID, elems_per_segment=4)
    assert len(res.evaluated) == 8
    feasible = [r for r in res.evaluated if r["allowable"] >= bound]
    assert res.best is not None and res.best["allowable"] >= bound
    assert res.best["compliance"] == max(r["compliance"] for r in feasible)
    # Thinner ribs are more compliant at equal other parameters.
    by = {(r["design"]["n_crossbeams"], r["design"]["inclination"], r["design"]["h_ribs"]): r for r in res.evaluated}
    for k in (3, 4):
        for inc in GRID["inclination"]:
            assert by[(k, inc, 0.0008)]["compliance"] > by[(k, inc, 0.001)]["compliance"]
    # An unreachable bound gives no optimum, not a wrong one.
    assert optimize_grid(1e3, {"n_crossbeams": [3]}, elems_per_segment=4).best is None


def test_pareto_front_keeps_only_non_dominated_designs():
    pts = [dict(valid=True, compliance=c, allowable=a, design={"i": i})
           for i, (c, a) in enumerate([(3.0, 1.0), (2.0, 2.0), (1.0, 3.0), (1.5, 1.5), (2.5, 0.5)])]
    front = pareto_front(pts)
    assert [p["design"]["i"] for p in front] == [0, 1, 2]


def test_bad_bound_is_an_options_error():
    with pytest.raises(fr.OptionsError):
        optimize_grid(-1.0, GRID)


def test_optimize_command_writes_its_report(tmp_path):
    out = tmp_path / "opt"
    # the report's layout; loose targets keep it quick (test_accuracy checks the default targets)
    assert main(["optimize", "--min-allowable", "1.5", "--quick", "--elems", "4", "--out", str(out), "--quiet",
                 "--target-disp", "0.01", "--target-force", "0.05"]) == 0
    text = (out / "optimize.md").read_text()
    assert "**Optimum**" in text and (out / "tradeoff.png").stat().st_size > 1000


def test_a_design_that_folds_at_the_reference_force_is_not_given_a_compliance():
    # the optimum quoted before the self-contact guard (k = 2, 20°, −5°, simple, 0.8 mm): its
    # members touch at 0.28 N, below the 0.4 N of the compliance; FinRay.solve now raises
    # SelfContactError there, and the evaluation records it instead of a folded |d| (or a crash)
    import math

    from finray_rs.optimize import evaluate_tradeoff

    d = dict(n_crossbeams=2, top_angle=math.radians(20), inclination=math.radians(-5), connection="simple",
             h_ribs=0.0008, h_sides=0.0008)
    r = evaluate_tradeoff(d)
    assert r["compliance"] == math.inf and r["reason"].startswith("self-contact")
    assert r["kind"] == "self-contact" and r["allowable"] < 0.4
