"""Accuracy targets (finray_rs.accuracy): the Richardson estimate against closed forms and a much
finer mesh, and the commands print no number whose estimated error exceeds its target."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

import finray_rs as fr
from finray_rs.accuracy import Estimate, converge, format_estimate, richardson_error
from finray_rs.joints import build_finger
from finray_rs.study import evaluate_design_accurate


def test_richardson_is_exact_on_a_pure_h2_sequence():
    # v(n) = L + C / n^2: the error of v(16) is C / 256 exactly
    L, C = 1.7, 3.0
    v = [L + C / n**2 for n in (4, 8, 16)]
    assert richardson_error(v[1] - v[0], v[2] - v[1]) == pytest.approx(C / 256, rel=1e-12)


def test_an_accidentally_small_last_difference_does_not_shrink_the_estimate():
    # the last change is 0 (two error sources cancel), the previous one was 0.1: the estimate
    # keeps the h² rate of the previous difference instead of claiming 0
    assert richardson_error(0.1, 0.0) == pytest.approx(0.1 / 12)


def test_slower_than_h2_uses_the_observed_rate_and_no_contraction_is_not_converged():
    # first order: differences halve, the tail equals the last difference
    assert richardson_error(0.2, 0.1) == pytest.approx(0.1)
    assert math.isinf(richardson_error(0.1, 0.1))
    assert richardson_error(1e-9, 1e-9, tolerance=1e-6) == pytest.approx(2e-9)  # settled at its floor


def test_converge_stops_at_the_first_mesh_meeting_every_tolerance():
    seen = []

    def evaluate(n):
        seen.append(n)
        return {"x": 2.0 + 1.0 / n**2}, None

    res = converge(evaluate, lambda key, vals: 1e-3)  # 1/32² < 1e-3 < 1/16²
    assert res.met and seen == res.levels == [4, 8, 16, 32]
    assert res.estimates["x"].error <= 1e-3
    # the true error of the reported value is within the estimate (pure h²: equal)
    assert abs(res.estimates["x"].value - 2.0) == pytest.approx(res.estimates["x"].error, rel=1e-9)


def test_format_marks_a_missed_target():
    assert format_estimate(Estimate(1.6241, 0.0021, 0.008), unit="N") == "1.624 ± 0.002 N"
    assert format_estimate(Estimate(1.6241, 0.02, 0.008)).endswith("!")
    assert format_estimate(Estimate(11.12, 1.3e-5, 1e-3)) == "11.120 ± 1e-05"


def test_the_estimate_is_honest_against_a_much_finer_mesh():
    """The default finger, paper model, 0.8 N: every reported |d| and the allowable force at
    C4 (a limit point) against 128 elements per segment (4x finer than the chosen mesh)."""
    res = evaluate_design_accurate({}, (0.8,), model="paper", allowable=False)
    assert res["targets_met"]
    n = res["mesh"]["elems_per_segment"]
    ref = build_finger("paper", {}, elems_per_segment=128)
    for i in range(1, 5):
        d_ref = ref.solve(i, 0.8).displacement(ref.node(i))
        err = abs(res["displacement"][i][0] - d_ref)
        est = res["errors"]["displacement"][i][0]
        assert err <= 1e-3 * d_ref  # the target is met
        assert err <= 2 * est + 1e-6 * d_ref, (i, n, err, est)  # and the estimate is honest

    # the allowable force at C4 on the 4, 8, 16, 32 sequence against 128 elements per segment
    def evaluate(m):
        a = build_finger("paper", {}, elems_per_segment=m).max_allowable_force(4)
        return {"F": (a.force, a.kind)}, a

    conv = converge(evaluate, lambda key, vals: 5e-3 * vals[key][0] if isinstance(vals[key], tuple) else
                    5e-3 * vals[key])
    F_ref = build_finger("paper", {}, elems_per_segment=128).max_allowable_force(4).force
    est = conv.estimates["F"]
    assert conv.met and abs(est.value - F_ref) <= 5e-3 * F_ref
    assert 0.5 * est.error <= abs(est.value - F_ref) <= 1.5 * est.error, (est, F_ref)
    # the 4-element mesh of the old main job was > 10 % high, in the unsafe direction
    assert build_finger("paper", {}, elems_per_segment=4).max_allowable_force(4).force > 1.1 * F_ref


_PM = re.compile(r"(-?\d+\.\d+) ± (\d+\.\d+|\de[-+]\d+|\?)( !)?")


def _numbers(text: str):
    """(line, value, error, flagged) of every "value ± error" on the lines of ``text``."""
    for line in text.splitlines():
        for m in _PM.finditer(line):
            err = math.inf if m.group(2) == "?" else float(m.group(2))
            yield line, float(m.group(1)), err, bool(m.group(3))


def test_the_main_job_prints_no_number_above_its_target(capsys):
    from finray_rs.cli import main

    assert main(["--forces", "0.8", "--no-plot"]) == 0
    out = capsys.readouterr().out
    disp = out.split("displacement magnitude", 1)[1].split("maximum allowable force", 1)[0]
    allow = out.split("maximum allowable force [N]", 1)[1].split("total time", 1)[0]
    nums = list(_numbers(disp))
    assert len(nums) == 4 * 2 + 4 * 2  # |d| of 4 nodes x 2 models, (u, w) of 4 nodes
    for line, v, e, flagged in nums:
        assert not flagged, line
    # |d| within 0.1 % of itself: the printed error meets the target it claims
    for line, v, e, flagged in list(_numbers(disp.split("displacement (u, w)")[0])):
        assert e <= 1e-3 * abs(v) + 5e-4, line  # + half a unit of the last printed digit
    forces = list(_numbers(allow))
    assert len(forces) == 5 * 2
    for line, v, e, flagged in forces:
        if flagged:  # only a node's self-contact force may miss (first order, docs/accuracy.md)
            assert "self-contact" in line and not line.startswith("finger"), line
        else:
            assert e <= 5e-3 * v + 5e-4, line
    finger = next(ln for ln in allow.splitlines() if ln.startswith("finger"))
    assert "!" not in finger
    # the finger's allowable force of the paper's model: the converged 1.6235 N within the error
    paper = list(_numbers(finger))[1]
    assert abs(paper[1] - 1.6235) <= paper[2] + 5e-4


def test_joint_model_is_first_class():
    j = fr.JointFinRay(elems_per_segment=8)
    assert repr(j).startswith("JointFinRay(") and "rigid_zones=0.38" in repr(j)
    a = j.max_allowable_force(4)
    assert a.kind == "limit" and 1.5 < a.force < 1.8
    sols = j.solve_many([(2, 0.8), (4, 0.4)])
    assert (sols[0].states == j.solve(2, 0.8).states).all()
    assert (fr.solve_designs([j], 2, 0.8)[0].states == sols[0].states).all()
    same = fr.JointFinRay(segment_elems=[8] * 14)
    assert (same.solve(2, 0.8).states == sols[0].states).all()
    with pytest.raises(fr.ModelError, match="segment_elems"):
        fr.JointFinRay(segment_elems=[8] * 3)
    with pytest.raises(fr.ModelError, match="model"):
        build_finger("continuum", {})


def test_scene_files_take_the_model(tmp_path):
    from finray_rs.scene import parse_scene, solve_scene

    scene = {"title": "t", "finger": {"n_crossbeams": 2, "elems_per_segment": 4, "model": "joint"},
             "loads": [{"node": 1, "force": [0.4, 0.0]}]}
    res = solve_scene(parse_scene(scene))[0]
    j = fr.JointFinRay(n_crossbeams=2, elems_per_segment=4)
    assert res["model"] == "joint" and res["cases"][0]["uw_m"][0] == list(j.solve(1, 0.4).displacements[j.node(1), :2])
    assert res["estimated_error"] is not None
    with pytest.raises(fr.SceneError, match="model"):
        parse_scene({**scene, "finger": {**scene["finger"], "model": "beam"}})


def test_solve_prints_no_number_above_its_target(capsys):
    from pathlib import Path

    from finray_rs.cli import main

    scene = Path(__file__).resolve().parent.parent / "examples" / "default_finger.toml"
    assert main(["solve", str(scene)]) == 0
    out = capsys.readouterr().out
    assert "joint model" in out and "! above the target" not in out
    rel = float(re.search(r"estimated error ([0-9.e+-]+) of the largest", out).group(1))
    assert rel <= 1e-3
    for block in out.split("  load ")[1:]:
        nums = list(_numbers(block))
        assert nums and not any(f for *_, f in nums)
        largest = max(v for line, v, e, f in nums if "|d|" in line)
        for line, v, e, flagged in nums:
            assert e <= 1e-3 * largest + 5e-5, line  # the bound printed is the target-meeting one


def test_study_prints_no_number_above_its_target(tmp_path, capsys):
    from finray_rs.cli import main

    assert main(["study", "--only", "inclination", "--forces", "0.8", "--no-plot", "--quiet",
                 "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    rows = [ln for ln in out.splitlines() if ln.strip().startswith("inclination:")]
    assert len(rows) == 3
    for line in rows:
        nums = list(_numbers(line))
        assert len(nums) == 2 and not any(f for *_, f in nums), line  # |d| and the finger's force
        (_, d, e_d, _), (_, F, e_F, _) = nums
        assert e_d <= 1e-3 * d + 5e-4 and e_F <= 5e-3 * F + 5e-4, line
    report = (tmp_path / "report.md").read_text()
    cells = [m for m in _PM.finditer(report)]
    assert cells
    for m in cells:
        if m.group(3):  # marked: only a node's force, a self-contact or one whose kind changes with the mesh
            before, tail = report[m.start() - 3:m.start()], report[m.end():m.end() + 20]
            assert "**" not in before, report[m.start() - 40:m.end() + 40]  # never the finger's force
            assert "self-contact" in tail or m.group(2) == "?", report[m.start() - 40:m.end() + 40]


def test_optimize_prints_no_number_above_its_target(tmp_path, capsys):
    from finray_rs.cli import main

    assert main(["optimize", "--quick", "--no-plot", "--quiet", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "optimize.md").read_text()
    nums = list(_numbers(text))
    assert len(nums) >= 4  # the optimum's two numbers and at least one front row
    for line, v, e, flagged in nums:
        assert not flagged, line


def test_time_to_accuracy_reaches_a_tighter_target_on_a_finer_mesh():
    from finray_rs.time_to_accuracy import time_to_accuracy

    s1, n1, met1 = time_to_accuracy({"n_crossbeams": 2}, "paper", "displacement", 1e-2)
    s2, n2, met2 = time_to_accuracy({"n_crossbeams": 2}, "paper", "displacement", 1e-5)
    assert met1 and met2 and n1 == 16 and n2 > n1 and s1 > 0


def test_solve_with_objects_prints_every_contact_force_within_its_target(tmp_path, capsys):
    """A cylinder pressed 2.5 mm into the default finger at C2: each printed contact force
    (|F|, Fx, Fy) carries its Richardson error, within 0.5 % of |F|, on the mesh chosen for
    it (finray_rs.contact_accuracy)."""
    from finray_rs.cli import main

    scene = tmp_path / "press.toml"
    scene.write_text('title = "press"\n[finger]\nelems_per_segment = 4\n[[objects]]\nshape = "circle"\n'
                     'radius = 0.010\nat_node = 2\n[contact]\ntravel = 0.0025\nsteps = 1\n')
    assert main(["solve", str(scene)]) == 0
    out = capsys.readouterr().out
    assert "target 0.5 % of |F|" in out and "! = above it" not in out
    rows = [ln for ln in out.splitlines() if ln.strip().startswith("travel")]
    assert len(rows) == 2
    nums = list(_numbers(rows[-1]))
    assert len(nums) == 3, rows[-1]
    (_, mag, e_mag, _), *_ = nums
    assert mag > 0.1
    for line, v, e, flagged in nums:
        assert not flagged and e <= 5e-3 * mag + 5e-5, line
    # the reported |F| against a finer mesh than the one chosen (32 elements per segment): within its target
    from finray_rs.scene import _solve_contact, load_scene

    sc = load_scene(str(scene))
    ref = _solve_contact(build_finger("paper", sc.fingers[0].params, elems_per_segment=32), sc)["force_N"][-1][0]
    assert abs(mag - math.hypot(*ref)) <= 5e-3 * mag


_PRESS = Path(__file__).resolve().parents[1] / "examples" / "press_cylinder.toml"


def _press_rows(out: str) -> list:
    return [ln for ln in out.splitlines() if ln.strip().startswith("travel")]


def test_the_press_example_prints_every_contact_force_within_its_target(capsys):
    """`finray solve examples/press_cylinder.toml` (paper model, the default with objects; 4
    steps to 10 mm): every printed |F|, Fx, Fy has an estimated error within 0.5 % of |F|, and
    each |F| is within that of a 64-element-per-segment solve (an independent, finer mesh)."""
    from finray_rs.cli import main
    from finray_rs.scene import _solve_contact, load_scene

    assert main(["solve", str(_PRESS)]) == 0
    rows = _press_rows(capsys.readouterr().out)
    assert len(rows) == 5
    sc = load_scene(str(_PRESS))
    ref = _solve_contact(build_finger("paper", sc.fingers[0].params, elems_per_segment=64), sc)["force_N"]
    for row, forces in zip(rows, ref):
        nums = list(_numbers(row))
        assert len(nums) == 3, row
        mag = nums[0][1]
        for line, v, e, flagged in nums:
            assert not flagged and e <= 5e-3 * mag + 5e-5, line
        assert abs(mag - math.hypot(*forces[0])) <= 5e-3 * mag + 5e-5, (row, forces[0])


def test_the_tradeoff_figure_draws_the_front_at_its_reevaluated_values_with_errors():
    pytest.importorskip("matplotlib")
    from types import SimpleNamespace

    from finray_rs.figures import tradeoff_figure

    screened = [{"valid": True, "compliance": 0.01 * (1 + j), "allowable": 2.0 - 0.3 * j} for j in range(4)]
    res = SimpleNamespace(evaluated=screened, front=screened[:2], best=screened[1])
    refined = [{"compliance": 0.0101, "compliance_error": 1e-6, "allowable": 1.98, "allowable_error": 0.004},
               {"compliance": 0.0202, "compliance_error": 2e-6, "allowable": 1.69, "allowable_error": 0.003}]
    fig = tradeoff_figure(res, 1.5, 2, fine={"front": refined, "best": refined[1]}, screen_elems=8)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("screening mesh (8 el./seg.; error not estimated" in t for t in labels), labels
    assert any("re-evaluated (± estimated mesh error" in t for t in labels), labels
    # the error bars are the refined errors: one vertical bar per front design, ± allowable_error
    bars = [c for c in ax.collections if c.__class__.__name__ == "LineCollection"]
    segs = [s for c in bars for s in c.get_segments() if abs(s[0][0] - s[1][0]) < 1e-12]
    assert sorted(round(abs(s[1][1] - s[0][1]) / 2, 6) for s in segs) == [0.003, 0.004]
