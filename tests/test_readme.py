"""Every ```python block of README.md runs as written, and prints what the README shows.

A python block followed (after at most one short line of prose, e.g. "prints") by a plain
``` block has that block as its expected output: the printed lines must equal it. In an
expected line that reports a time ("ms", " s "), numbers are not compared (timings vary);
everything else, numbers included, is compared as text. Each block runs on its own, in a
fresh namespace and a temporary working directory, so none may depend on another.
"""

from __future__ import annotations

import contextlib
import io
import pathlib
import re

import pytest

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"

_FENCE = re.compile(r"^```(\w*)\s*$")


def readme_blocks(text: str) -> list[tuple[int, str, str | None]]:
    """[(line number, python source, expected output or None)] of the README's python blocks."""
    lines = text.splitlines()
    fences = []  # (start line, language, body)
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if m:
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            fences.append((i, m.group(1), "\n".join(lines[i + 1:j]), j))
            i = j + 1
        else:
            i += 1
    out = []
    for k, (start, lang, body, end) in enumerate(fences):
        if lang != "python":
            continue
        expected = None
        if k + 1 < len(fences):
            nstart, nlang, nbody, _ = fences[k + 1]
            between = [ln for ln in lines[end + 1:nstart] if ln.strip()]
            if nlang in ("", "text") and len(between) <= 1 and all(len(ln) < 120 for ln in between):
                expected = nbody
        out.append((start + 1, body, expected))
    return out


BLOCKS = readme_blocks(README.read_text(encoding="utf-8"))
_TIME = re.compile(r"\bms\b|\bs\b|seconds")
_NUM = re.compile(r"[-+]?\d+(\.\d+)?([eE][-+]?\d+)?")


def _same_line(got: str, want: str) -> bool:
    if _TIME.search(want):
        return _NUM.sub("#", got).split() == _NUM.sub("#", want).split()
    return got.split() == want.split()


def test_the_readme_has_python_blocks_with_outputs():
    assert len(BLOCKS) >= 5
    assert sum(e is not None for _, _, e in BLOCKS) >= 4


def test_line_comparison_ignores_only_timings():
    assert _same_line("100 frames, median 0.21 ms per estimate", "100 frames, median 0.17 ms per estimate")
    assert not _same_line("F = 0.6031 ± 0.0050 N", "F = 0.6032 ± 0.0050 N")


@pytest.mark.parametrize("line, source, expected", BLOCKS, ids=[f"README.md:{b[0]}" for b in BLOCKS])
def test_readme_block_runs_and_prints_what_the_readme_shows(line, source, expected, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(compile(source, f"README.md:{line}", "exec"), {"__name__": "__readme__"})
    if expected is None:
        return
    got = [ln for ln in buf.getvalue().splitlines() if ln.strip()]
    want = [ln for ln in expected.splitlines() if ln.strip()]
    assert len(got) == len(want), f"printed:\n{buf.getvalue()}\nREADME shows:\n{expected}"
    for g, w in zip(got, want):
        assert _same_line(g, w), f"printed {g!r}, README shows {w!r}"
