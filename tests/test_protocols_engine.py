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
    assert eng.next_step == "ramp"
    t = eng.rig.rig_time_s
    assert t < 5.0                                     # pre-load only, no ramp yet
    assert eng.resume() == "done" and eng.exit_status == "success"
    assert eng.rig.rig_time_s > t + 1.0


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
    assert eng.rig.rig_time_s == pytest.approx(hit[0], abs=1e-9)
    assert (eng.rig.modes() == 0).all()


def test_a_plan_without_auto_zero_is_refused_before_anything_moves():
    eng, docs = engine()
    plan = [ps.Msg("set_mode", {"axis": "SI", "mode": "force", "setpoint": 0.0}),
            ps.Msg("segment", {"name": "pre-load", "role": "preload",
                               "waveforms": {"SI": move(0.0, 10.0, 1.0)}, "settle": None,
                               "settle_max_s": 0.0})]
    with pytest.raises(PlanError) as exc:
        eng.run(plan)                                  # a list: dry-run whole
    assert exc.value.field == "auto_zero" and eng.rig.rig_time_s == 0.0
    assert docs.items == []                            # refused before the start document
    eng2, docs2 = engine()

    def late():                                        # a generator: checked at dispatch
        yield from ps.segment("move", "other", {"SI": move(0.0, 1e-4, 0.5)})
        yield from ps.set_mode("AP", "force", 0.0)
        yield from ps.segment("bad", "other", {})
    with pytest.raises(PlanError):
        eng2.run(late())
    # refused before the second segment: only the first moved, then the rig holds
    assert eng2.exit_status == "aborted" and eng2.rig.rig_time_s < 2.0
    assert (eng2.rig.modes() == 0).all()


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
    # a user's own material pair runs on the Winkler bed (built from the materials;
    # the macro-element needs an SPH calibration per family)
    s = run_sop("fc", specimen="winkler", speedup=10.0, out=out,
                rig_options={"materials": soft_pair()})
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


def test_interrupt_mid_ramp_holds_the_rig_and_stops_as_interrupted():
    eng, docs = engine(speedup=1.0)

    def interrupt_in_ramp(name, doc):
        if name == "samples" and doc["role"] == "ramp":
            eng.interrupt("SIGINT received")

    eng.subscribe(interrupt_in_ramp)
    assert eng.run(fc()) == "done" and eng.exit_status == "interrupted"
    stop = docs.items[-1][1]
    assert docs.items[-1][0] == "stop" and stop["reason"] == "SIGINT received"
    assert stop["step"] == "ramp" and stop["rig_time_s"] == eng.rig.rig_time_s
    assert (eng.rig.modes() == 0).all()                 # every axis holds its pose
    assert "return" not in docs.names("step")


def test_plans_receive_answers_and_the_dry_pass_names_the_steps():
    eng, docs = engine()
    seen = {}

    def probe():
        yield from ps.step("probe", "-", "answers")
        seen["read"] = yield from ps.read()
        assert seen["read"]["setup"] == "fc"          # in the dry pass as well
        yield from ps.auto_zero()
        seen["sp"] = yield from ps.set_mode("SI", "force", 5.0)
        seen["res"] = yield from ps.segment("touch", "other", {"SI": move(5.0, 10.0, 0.5)},
                                            ("SI", 1.0, 0.2), 20.0)
        seen["snap"] = yield from ps.snapshot("after")

    from protocols.plans import Plan
    eng.run(Plan("probe", probe))
    assert eng.plan_steps == ["probe"] and eng.exit_status == "success"
    assert seen["read"]["zeroed"] is False and seen["sp"] == 5.0
    assert seen["res"].status == "done" and seen["res"].load[2] == pytest.approx(10.0, abs=3.0)
    assert seen["snap"]["label"] == "after" and len(seen["snap"]["cage_pose"]) == 6
    assert eng.check(fc()).steps == [
        "warm-up", "fixture set-up", "specimen", "rig settings", "control parameters", "ramp",
        "return"]
