"""The quick mode of scripts/fit_flutter_derivatives.py runs and reports the required keys."""

import json
import runpy
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "fit_flutter_derivatives.py"


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("fd")
    ns = runpy.run_path(str(SCRIPT), run_name="fit_flutter_derivatives")
    ns["main"](["--quick", "--json", str(out / "r.json"), "--out", str(out)])
    return json.loads((out / "r.json").read_text()), out


def test_quick_report_has_the_required_keys(report):
    rep, out = report
    assert set(rep["angles"]) == {"-3", "+0", "+3"}
    for a in rep["angles"].values():
        assert a["min_d"] > 0
        assert {"H1", "H2", "H3", "A1", "A2", "A3"} <= set(a["rms_per_derivative"])
        assert set(a["parameters"]["pairs"]) == {"Lh", "La", "Mh", "Ma"}
    assert rep["theodorsen_max_rel_error"] < 0.03
    assert rep["thesis_published_fit"]["unphysical"]
    assert set(rep["qingzhou_damping"]["speeds_m_s"]) == {24.0, 28.0, 32.0, 36.0, 42.0}
    est = rep["qingzhou_damping"]["section_estimate"]["zeta_times_mass_per_length_kg_m"]
    assert all(len(v) == 5 for v in est.values())
    assert all(Path(f).is_file() for f in rep["figures"])
    assert (out / "r.json").is_file()


def test_qingzhou_branch_runs_on_a_stand_in_modal_model(monkeypatch):
    # The Qingzhou ModalModel is built by another helper; the script imports it lazily. A stand-in
    # module (a sine-mode deck) exercises that branch of the report.
    import sys
    import types

    from torchbuffet.aero.flutter_derivatives import qingzhou_flutter_derivatives
    from torchbuffet.aero.rational import fit_rational
    from torchbuffet.aero.section import SectionAero

    from .synthetic import sine_deck

    fake = types.ModuleType("torchbuffet.structure.bridges.qingzhou")
    fake.qingzhou_modal_model = lambda case, n_modes: sine_deck(n_pts=21)
    monkeypatch.setitem(sys.modules, "torchbuffet.structure.bridges.qingzhou", fake)
    ns = runpy.run_path(str(SCRIPT), run_name="fit_flutter_derivatives")
    fd = qingzhou_flutter_derivatives(0)
    out = ns["qingzhou_damping"](SectionAero.qingzhou(), fit_rational(fd), fd)
    assert out["available"] and out["mode_index"] == 0
    z = out["zeta_ae"]
    assert all(len(v) == 5 for v in z.values())
    assert all(v > 0 for v in z["quasi_steady_consistent"])
    assert len(out["rayleigh_uncorrected_delta_zeta"]["first_torsional"]) == 5
