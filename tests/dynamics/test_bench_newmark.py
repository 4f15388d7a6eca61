"""The micro-benchmark's quick mode runs and reports what it promises."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_bench_newmark_quick_mode_writes_complete_json(tmp_path):
    out = tmp_path / "bench.json"
    subprocess.run(
        [
            sys.executable,
            "scripts/bench_newmark.py",
            "--quick",
            "--threads",
            "1",
            "--json",
            str(out),
        ],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        check=True,
        capture_output=True,
    )
    report = json.loads(out.read_text())
    rows = report["results"]
    assert {(r["dtype"], r["batch"], r["form"]) for r in rows} == {
        (d, b, f)
        for d in ("float64", "float32")
        for b in (1, 64, 512)
        for f in ("structured", "dense")
    }
    for r in rows:
        assert r["realisation_steps_per_second"] == pytest.approx(
            r["steps_per_second"] * r["batch"]
        )
        assert r["gemm_fraction"] > 0
    # the reference loop computes the same thing
    assert report["reference_loop"]["max_relative_difference_to_integrator"] < 1e-10
