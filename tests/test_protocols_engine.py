"""The run engine: documents, step / pause / resume / abort, plan checks, event stops."""
import numpy as np
import pytest

from controllers.gains import load
from protocols import plan_stubs as ps
from protocols.errors import PlanError
from protocols.plans import fc, sop
from protocols.recording import documents, open_run, run_status
from protocols.run_engine import RunEngine
from protocols.sop import run_sop
from rig.commands import RigCommands
from rig.waveform import move
from solver.materials.library import material_from_dict


class Docs:
    def __init__(self):
        self.items = []

    def __call__(self, name, doc):
        self.items.append((name, doc))

    def names(self, kind):
        return [d["name"] for n, d in self.items if n == kind]


def engine(speedup=100.0):
    docs = Docs()
    return RunEngine(RigCommands.create("fc", speedup=speedup), [docs]), docs


def test_documents_frame_the_run_and_name_the_sop_steps():
    eng, docs = engine()
    assert eng.run(fc(), {"plan": "fc"}) == "done" and eng.exit_status == "success"
    kinds = [n for n, _ in docs.items]
    assert kinds[0] == "start" and kinds[-1] == "stop" and "samples" in kinds
    assert [s for s in docs.names("step") if s != "mount"] == [
        "warm-up", "fixture set-up", "specimen", "rig settings", "control parameters", "ramp",
        "return"]
    start = docs.items[0][1]
    for key in ("uid", "plan", "setup", "specimen", "material", "gains", "versions"):
        assert key in start, key


def test_step_pause_resume():
    eng, docs = engine()
    eng.open(fc())
    assert eng.step() == "paused" and docs.names("step") == ["warm-up"]
    eng.step()
    assert docs.names("step")[-1] == "mount"
    # a pause requested during "control parameters" holds before the ramp starts
    docs_pause = lambda n, d: eng.pause() if n == "step" and d["name"] == "control parameters" else None
    eng.subscribe(docs_pause)
    assert eng.resume() == "paused"
    assert eng.msgs[eng.cursor].kwargs["name"] == "ramp"
    t = eng.rig.m.rig_time_s
    assert t < 5.0                                     # pre-load only, no ramp yet
    assert eng.resume() == "done" and eng.exit_status == "success"
    assert eng.rig.m.rig_time_s > t + 1.0


def test_abort_during_a_step_holds_the_rig_and_stops():
    eng, docs = engine(speedup=1.0)
    hit = []

    def abort_in_ramp(name, doc):
        if name == "samples" and doc["role"] == "ramp" and not hit:
            hit.append(doc["raw"][-1, 0])
            eng.abort("operator abort")

    eng.subscribe(abort_in_ramp)
    eng.run(fc())
    assert eng.exit_status == "aborted" and docs.items[-1][1]["reason"] == "operator abort"
    # the ramp ended at the first data chunk (5 s of rig time), all axes now held
    assert eng.rig.m.rig_time_s == pytest.approx(hit[0], abs=1e-9)
    assert (eng.rig.m.modes() == 0).all()


def test_a_plan_without_auto_zero_is_refused_before_anything_moves():
    eng, _ = engine()
    plan = [ps.set_mode("SI", "force", 0.0),
            ps.segment("pre-load", "preload", {"SI": move(0.0, 10.0, 1.0)})]
    with pytest.raises(PlanError) as exc:
        eng.run(iter(plan))
    assert exc.value.field == "auto_zero" and eng.rig.m.rig_time_s == 0.0


@pytest.mark.parametrize("kw, field", [({"preload_n": 5000.0}, "preload_n"),
                                       ({"peak_n": 5000.0}, "peak_n"),
                                       ({"sample": "SB-1301-02-B"}, "sample_id")])
def test_bad_plan_parameters_are_named(kw, field):
    with pytest.raises(PlanError) as exc:
        list(sop("fc", **kw))
    assert exc.value.field == field
    with pytest.raises(PlanError, match="setup"):
        run_sop("press")


def soft_pair():
    spec = dict(model="crushable_foam", poisson_ratio=0.3, k=0.9)
    return tuple(material_from_dict(n, dict(spec, youngs_modulus_mpa=e, density_kg_m3=rho,
                                            yield_mpa=y))
                 for n, e, rho, y in (("soft-20", 40.0, 320.0, 0.8), ("soft-30", 60.0, 480.0, 1.2)))


def test_vl_hard_stop_ends_a_run_on_a_very_soft_foam(tmp_path):
    out = tmp_path / "soft.h5"
    s = run_sop("fc", speedup=10.0, out=out, rig_options={"materials": soft_pair()})
    assert s["exit_status"] == "stopped"
    assert [e["name"] for e in s["events"]] == ["VL hard stop +/-9 mm"]
    assert s["peak_force_n"] < 2000.0                  # stopped long before 4 kN
    with open_run(out) as f:
        assert run_status(f)["exit_status"] == "stopped"
        ev = documents(f, "events")
        assert ev[0]["name"] == "VL hard stop +/-9 mm" and ev[0]["action"] == "stop_hold"
        raw = f["raw"][:]
        # the stop fires on the first tick past 9 mm of VL travel relative to the
        # reference (set after the pre-load): the last tick is past it, every earlier
        # one inside (exact: the monitor compares the recorded value itself)
        assert raw[-1, 9] < -9e-3 <= raw[-2, 9]
        assert np.abs(raw[:-1, 9]).max() <= 9e-3


def test_unstable_gains_are_detected_and_stop_the_run_cleanly(tmp_path):
    out = tmp_path / "unstable.h5"
    g = load().with_gain("force", "SI", "ki", 1e-4)
    s = run_sop("fc", speedup=10.0, gains=g, out=out)
    assert s["exit_status"] == "aborted" and s["events"][-1]["name"] == "unstable"
    assert s["sim_s"] < 5.0                             # caught within seconds
    with open_run(out) as f:
        assert run_status(f)["exit_status"] == "aborted" and f["raw"].shape[0] > 0
    g2 = load().with_gain("force", "FE", "ki", 3.0)
    s2 = run_sop("fc", speedup=10.0, gains=g2)
    assert s2["exit_status"] == "aborted" and s2["events"][-1]["name"] == "unstable"


def test_an_unload_monitor_ends_the_ramp_and_returns_to_start():
    from rig.event_monitor import Monitor
    col = Docs()
    mon = Monitor("load", "VL", -100.0, 1500.0, "unload", "VL above 1.5 kN")
    s = run_sop("bsj", speedup=100.0, extra_monitors=(mon,), subscribers=(col,))
    assert s["exit_status"] == "stopped" and s["events"][0]["action"] == "unload"
    assert col.names("step")[-1] == "return"
    # the monitor fired on the first raw tick above 1.5 kN: the filtered peak is at most that
    assert s["peak_force_n"] <= 1500.0 + 1.0
    final = [d for n, d in col.items if n == "samples"][-1]["raw"][-1]
    # back at the reference pose: at most the 10 N pre-load remains (+1 N for noise)
    assert np.abs(final[7:13]).max() < 1e-5 and final[3] < 11.0
