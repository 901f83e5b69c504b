"""benchmarks/marrow_study.py keeps a run the solver stops: its diagnosis and depth go into
the study's JSON, the study goes on, and a rerun does not retry it."""
import json

from benchmarks import marrow_study as ms
from solver.sph.errors import SimulationError


class _History:
    depth_m = [0.0, 0.6e-3, 1.25e-3]


def test_a_run_the_solver_stops_is_kept_with_its_diagnosis_and_not_retried(tmp_path, monkeypatch):
    monkeypatch.setattr(ms, "OUT", tmp_path)
    # the connectivity table (no SPH) is not what this test is about: one row of zeros
    monkeypatch.setattr(ms, "connectivity_rows", lambda seeds: [dict.fromkeys(ms.CONN_UNITS, 0)])
    calls = []

    def indent(tip, bone, fraction, seed, resolution):
        calls.append((tip, fraction, resolution, seed))
        err = SimulationError(8153, 188, "kinetic energy", "exceeds 2 x energy put in", 8140)
        err.history = _History()
        raise err

    monkeypatch.setattr(ms.drivers, "indent", indent)
    argv = ["--resolutions", "4", "--seeds", "2", "--cases", "sharp:0.72", "--no-reference",
            "--tag", "t"]
    assert ms.main(argv) == 0
    assert calls == [("sharp", 0.72, 4, 0), ("sharp", 0.72, 4, 1)]     # the study went on
    meta = json.loads((tmp_path / "marrow_indent_t.json").read_text())
    failed = meta["failed"]
    assert [(f["tip"], f["marrow_fraction"], f["resolution"], f["seed"]) for f in failed] == \
        [("sharp", 0.72, 4, 0), ("sharp", 0.72, 4, 1)]
    assert failed[0]["depth_reached_m"] == 1.25e-3
    assert "SPH step 8153: particle 188: kinetic energy" in failed[0]["diagnosis"]
    assert ms.main(argv) == 0
    assert len(calls) == 2                                              # not retried
