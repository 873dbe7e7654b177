"""CI smoke run of the API fuzz target (tests/fuzz/fuzz_api.py, issue 14): a few hundred
generated calls of every public entry point through the watchdog, outside the known
core-bug regions (``--ci``); any crash, hang (> 10 s), undocumented exception type or
returned state failing the honesty checks fails the test, with the reproducers printed."""

from __future__ import annotations

import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def test_fuzz_smoke(tmp_path):
    out = tmp_path / "summary.json"
    proc = subprocess.run(
        [sys.executable, os.path.join(HERE, "fuzz", "fuzz_api.py"), "--examples", "400", "--ci",
         "--time-limit", "50", "--out", str(out)],
        capture_output=True, text=True, timeout=120,
    )
    summary = json.loads(out.read_text())
    c = summary["counts"]
    assert c["inputs"] >= 100, proc.stdout[-3000:]  # the watchdog really ran inputs
    found = {k: c[k] for k in ("crash", "hang", "undocumented", "honesty") if c[k]}
    assert not found, json.dumps(summary["examples"], indent=1)[:6000]
    assert proc.returncode == 0
    assert sum(sum(v.values()) for v in summary["inputs_by_entry_point"].values()) == c["inputs"] - c["crash"] - c["hang"]
    assert len(summary["inputs_by_entry_point"]) >= 12  # every public entry point was reached
