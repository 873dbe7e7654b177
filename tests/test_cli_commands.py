"""The ``finray`` command line: subcommands and their help, unknown commands, bounded
integers, study names, the optimizer's default bound, the progress bar and missing matplotlib."""

from __future__ import annotations

import io
import re
import subprocess
import sys

import pytest

import finray_rs
from finray_rs._cli_args import normalize_study_name, suggest_command
from finray_rs.cli import main
from finray_rs.study import Progress


def _run(*argv, timeout=300):
    return subprocess.run([sys.executable, "-m", "finray_rs", *argv], capture_output=True, text=True,
                          timeout=timeout)


def test_version_is_the_package_metadata_and_the_cli_prints_it():
    from importlib.metadata import version

    assert finray_rs.__version__ == version("finray_rs")
    proc = _run("--version")
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"finray {finray_rs.__version__}"


def test_top_level_help_lists_every_subcommand(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for cmd in ("run", "study", "solve", "optimize"):
        assert f"    {cmd} " in out
    assert "examples:" in out


@pytest.mark.parametrize("cmd, option", [("run", "--crossbeams"), ("study", "--only"), ("solve", "scene"),
                                         ("optimize", "--min-allowable")])
def test_each_subcommand_has_its_own_help_with_examples(cmd, option, capsys):
    assert main([cmd, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: finray {cmd}")
    assert option in out and "examples:" in out and f"finray {cmd}" in out.split("examples:")[1]


@pytest.mark.parametrize("word, guess", [("stduy", "study"), ("optimise", "optimize"), ("slove", "solve")])
def test_a_misspelt_command_says_did_you_mean(word, guess, capsys):
    assert main([word]) == 2
    err = capsys.readouterr().err
    assert f"did you mean {guess!r}" in err and "unknown command" in err


def test_an_unrelated_word_lists_the_commands():
    msg = suggest_command("xyzzy")
    assert "did you mean" not in msg and "run, study, solve, optimize" in msg


@pytest.mark.parametrize("argv, text", [
    (["-k", "99999999999999999999"], "integer in 1..50"),
    (["run", "--elems", "100000"], "integer in 1..1000"),
    (["optimize", "--node", "99"], "integer in 1..50"),
    (["study", "--workers", "0"], "integer in 1..1024"),
    (["optimize", "--min-allowable", "-1"], "positive"),
])
def test_out_of_range_integers_are_usage_errors(argv, text):
    proc = _run(*argv)
    assert proc.returncode == 2, proc.stderr
    assert text in proc.stderr and "Traceback" not in proc.stderr


def test_optimize_node_beyond_the_grid_is_a_clear_error(capsys):
    assert main(["optimize", "--quick", "--node", "4", "--no-plot", "--quiet"]) == 1
    assert "use a contact junction in 1..3" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["top-angle", "top_angle", "top angle", "Top-Angle"])
def test_study_names_accept_dashes_underscores_and_spaces(name):
    assert normalize_study_name(name) == "top angle"


def test_study_only_top_angle_with_a_dash_runs(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["study", "--only", "top-angle", "--elems", "2", "--forces", "0.2", "--no-allowable",
                 "--no-plot", "--out", str(out)]) == 0
    assert "top angle: 20 deg" in capsys.readouterr().out
    assert (out / "report.md").exists() and not (out / "summary.png").exists()


def test_unknown_study_names_the_choices(tmp_path, capsys):
    assert main(["study", "--only", "colour", "--out", str(tmp_path)]) == 1
    assert "top-angle" in capsys.readouterr().err


def test_optimize_quick_runs_without_a_bound(tmp_path, capsys):
    out = tmp_path / "opt"
    assert main(["optimize", "--quick", "--elems", "2", "--out", str(out), "--quiet",
                 "--target-disp", "0.01", "--target-force", "0.05"]) == 0  # layout only: loose targets
    text = (out / "optimize.md").read_text()
    assert text.startswith("# Most compliant finger with maximum allowable force >= 1.5 N")
    assert "| compliance [mm/N] | max. allowable force [N] |" in text
    assert (out / "tradeoff.png").exists()


def test_the_main_job_without_a_subcommand_equals_run(tmp_path):
    small = ["-k", "2", "--elems", "2", "--forces", "0.2", "--no-plot"]
    a, b = _run(*small), _run("run", *small)
    assert a.returncode == b.returncode == 0
    def strip(text):  # wall times differ between the runs
        return [re.sub(r"\d+\.\d s", "t s", ln) for ln in text.splitlines()]

    assert strip(a.stdout) == strip(b.stdout)


class _Stream(io.StringIO):
    def __init__(self, tty):
        super().__init__()
        self._tty = tty

    def isatty(self):
        return self._tty


@pytest.mark.parametrize("tty", [True, False])
def test_the_progress_bar_is_drawn_only_on_a_terminal(tty):
    stream = _Stream(tty)
    bar = Progress(3, "designs", stream=stream)
    for k in (1, 2, 3):
        bar(k)
    assert ("\r" in stream.getvalue()) is tty
    if not tty:
        assert stream.getvalue() == ""


def test_a_study_piped_to_a_log_has_no_carriage_returns(tmp_path):
    proc = _run("study", "--only", "connection", "--elems", "1", "--forces", "0.2", "--no-allowable",
                "--no-plot", "--out", str(tmp_path / "rep"))
    assert proc.returncode == 0, proc.stderr
    assert "\r" not in proc.stderr and "\r" not in proc.stdout


@pytest.fixture
def no_matplotlib(monkeypatch):
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError


@pytest.mark.parametrize("argv", [
    ["-k", "2", "--elems", "1", "--forces", "0.2"],
    ["study", "--only", "connection", "--elems", "1"],
    ["optimize", "--quick"],
])
def test_without_matplotlib_every_figure_path_says_how_to_get_it(argv, no_matplotlib, tmp_path, capsys):
    assert main(argv + ["--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "install finray_rs[plot]" in err and "--no-plot" in err and "Traceback" not in err


def test_without_matplotlib_no_plot_still_works(no_matplotlib, tmp_path, capsys):
    assert main(["-k", "2", "--elems", "2", "--forces", "0.2", "--no-plot"]) == 0
    assert "displacement magnitude" in capsys.readouterr().out


def test_without_matplotlib_the_plot_functions_raise_the_hint(no_matplotlib):
    with pytest.raises(finray_rs.MissingDependencyError, match=r"finray_rs\[plot\]"):
        finray_rs.plot(finray_rs.FinRay(elems_per_segment=1))


@pytest.mark.parametrize("argv", [["-k", "3", "--no-plot", "run"], ["run", "-k", "3", "--no-plot"],
                                  ["-k", "3", "run", "--no-plot"]])
def test_run_options_count_before_and_after_the_subcommand(argv):
    from finray_rs._cli_args import build_parser

    args = build_parser().parse_args(argv)
    assert (args.command, args.crossbeams, args.no_plot, args.elems, args.model) == ("run", 3, True, None, "joint")
