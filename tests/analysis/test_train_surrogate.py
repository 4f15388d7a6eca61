"""The surrogate-training script runs in its quick mode and learns its training data."""

import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "train_surrogate.py"


def test_given_quick_mode_when_trained_then_report_and_model_are_written(tmp_path):
    spec = importlib.util.spec_from_file_location("train_surrogate", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--quick", "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert (tmp_path / "surrogate.pt").is_file() and (tmp_path / "fit.png").is_file()
    # 8 training points, 3 smooth outputs, an MLP with ~1200 parameters: it must at least
    # interpolate its own training data to a few per cent (a broken fit is off by 10s of %).
    assert max(report["train_max_rel_error"].values()) < 0.05
    assert report["n_train"] + report["n_test"] == 10
