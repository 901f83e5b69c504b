"""The shipped macro-element calibrations against their cached SPH probes, their
smoothness in every parameter, the FC vs BSJ answer on the rig, and the calibrate
command's refusals."""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from solver import calibration as C
from solver import calibration_probes as P
from solver.macro_element import BOUNDS, load_params, shipped_materials
from solver.macro_quasistatic import push

FAMILIES = ("CF-Issa", "CF-Schulze")
#: Stated tolerances (RMS of the normalised errors, solver/calibration.py): the fitted
#: probes within FIT_TOL, the held-out x-y-held push within HELD_OUT_TOL.
FIT_TOL = 0.20
HELD_OUT_TOL = 0.35
#: At 4 kN the element's subsidence and tilt within these shares of the SPH's.
#: Joint centre at the implant: the socket on the cage top, 10 mm above its bottom.
JOINT_AT_IMPLANT_M = 0.010
AT_PEAK_TOL = {"sandwich_locked": 0.25, "sandwich_free": 0.25, "sandwich_xy_held": 0.35}


def _probes(family):
    p = load_params(family)
    res = p.provenance["resolution_per_edge"]
    out = {s.name: P.load(family, res, s.name) for s in P.PROBES}
    return p, {k: v for k, v in out.items() if v is not None}


def test_both_families_shipped():
    assert set(FAMILIES) <= set(shipped_materials())


@pytest.mark.parametrize("family", FAMILIES)
def test_shipped_calibration_reproduces_its_probes(family):
    """Recomputed from the cached SPH histories (no SPH run): fitted probes within
    FIT_TOL, the held-out one within HELD_OUT_TOL, and the file's residuals are these."""
    params, results = _probes(family)
    mpar = params.packed()
    for name, res in results.items():
        data = C.ProbeData.of(res)
        if name.startswith("u_"):
            v = C._uniform(params.values, name.split("_")[1])
            r = C.rms(C.probe_residual(C.pack(v), data))
        else:
            r = C.rms(C.probe_residual(mpar, data))
        fitted = next(s for s in params.provenance["runs"] if s["probe"] == name)["fitted"]
        assert r < (FIT_TOL if fitted else HELD_OUT_TOL), name
        key = name if fitted else f"held_out_{name}"
        assert r == pytest.approx(params.residual[key], abs=2e-5)


@pytest.mark.parametrize("family", FAMILIES)
def test_peak_subsidence_and_tilt_against_sph(family):
    params, results = _probes(family)
    cal = C.Calibration(family, 0, params.values, {}, {}, [], "")
    rep = C.report(cal, results, forces_n=(4000.0 * 0.97,))
    for row in rep["table"]:
        tol = AT_PEAK_TOL[row["probe"]]
        assert row["macro_subsidence_mm"] == pytest.approx(row["sph_subsidence_mm"], rel=tol)
        if row["probe"] != "sandwich_locked":
            assert row["macro_tilt_deg"] == pytest.approx(row["sph_tilt_deg"], rel=tol)


def _fc_at_4kn(values):
    r = push(C.pack(values), np.linspace(0.0, 4000.0, 41), (False,) * 6)
    assert r.done == 41
    return r.subsidence_m[-1], abs(r.pose[-1, 4])


@pytest.mark.parametrize("family", FAMILIES)
def test_smooth_in_every_parameter(family):
    """+/-5 % on any parameter moves the FC-like (all free) subsidence and rotation at
    4 kN by a few percent (under 15 %), and +2.5 % lands between 0 and +5 % (no jump)."""
    v0 = load_params(family).values
    w0, t0 = _fc_at_4kn(v0)
    for key in BOUNDS:
        if v0[key] == 0.0:
            continue
        out = {}
        for f in (-0.05, 0.025, 0.05):
            v = dict(v0)
            v[key] = v0[key] * (1.0 + f)
            if key == "lever_m":
                v["lever_y_m"] = v0["lever_y_m"]
            out[f] = _fc_at_4kn(v)
        for i, base in enumerate((w0, t0)):
            for f in (-0.05, 0.05):
                assert abs(out[f][i] / base - 1.0) < 0.15, (key, f, i)
            lo, hi = sorted((base, out[0.05][i]))
            span = hi - lo
            assert lo - 0.25 * span - 1e-6 * base <= out[0.025][i] <= hi + 0.25 * span + 1e-6 * base, key


def test_fc_rotates_and_subsides_more_than_bsj_on_the_rig():
    """The SOP on the macro-element: FC rotation several times
    BSJ's, FC subsidence above it by 5 % or more (the SPH: 20 %); BSJ with the joint at the implant as well as on
    the 12.7 cm pushrod, over joint friction 0.05-0.15."""
    from protocols.sop import run_sop
    fc = run_sop("fc", specimen="macro")
    assert fc["exit_status"] == "success"
    for mu in (0.05, 0.15):
        for height in (0.127, JOINT_AT_IMPLANT_M):
            bsj = run_sop("bsj", specimen="macro",
                          rig_options={"joint_friction": mu, "pushrod_length_m": height})
            assert bsj["exit_status"] == "success"
            assert abs(fc["rotation_deg"]) > 4.0 * abs(bsj["rotation_deg"]), (mu, height)
            assert fc["axial_subsidence_mm"] > 1.05 * bsj["axial_subsidence_mm"], (mu, height)


# ---------------------------------------------------------------- calibrate command

def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "protocols.cli", *args], capture_output=True,
                          text=True, cwd=cwd)


def test_calibrate_requires_from_sph(tmp_path):
    r = _cli("calibrate", "--out", str(tmp_path / "r.toml"))
    assert r.returncode == 2 and "--from-sph" in r.stderr
    assert not (tmp_path / "r.toml").exists()


@pytest.mark.parametrize("args, flag", [(["--resolution", "2"], "--resolution"),
                                        (["--out", "."], "--out"),      # a folder
                                        (["--out", "r.txt"], "--out")])
def test_calibrate_bad_flags(tmp_path, args, flag):
    base = ["calibrate", "--from-sph", "--out", str(tmp_path / "r.toml")]
    r = _cli(*base, *args, cwd=tmp_path)
    assert r.returncode == 2 and flag in r.stderr and "allowed" in r.stderr


def test_failed_probe_stops_calibration_naming_it(tmp_path, monkeypatch, capsys):
    """A probe whose SPH run fails: exit 4, the probe named, nothing written."""
    from protocols import cli

    def failing(spec, material, resolution, samples=160, on_sample=None):
        raise P.ProbeFailed(spec.name, "particles escaped the domain")

    monkeypatch.setattr(P, "run_probe", failing)
    out = tmp_path / "reduced.toml"
    code = cli.main(["calibrate", "--from-sph", "--resolution", "5", "--cache", str(tmp_path),
                     "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 4
    assert "u_weak_locked" in err and "nothing written" in err
    assert not out.exists() and not list(tmp_path.glob("*.toml*"))


@pytest.mark.slow
def test_calibrate_command_refits_the_shipped_schulze_set(tmp_path):
    """From the cached probes (no SPH run): the command writes a file whose parameters
    reproduce the shipped set's FC-like response at 4 kN within 2 %."""
    out = tmp_path / "reduced.toml"
    res = load_params("CF-Schulze").provenance["resolution_per_edge"]
    r = _cli("calibrate", "--from-sph", "--material", "CF-Schulze", "--resolution", str(res),
             "--cached-only", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    assert "sandwich_free" in r.stdout
    mine = load_params("CF-Schulze", out)
    w, t = _fc_at_4kn(mine.values)
    w0, t0 = _fc_at_4kn(load_params("CF-Schulze").values)
    assert w == pytest.approx(w0, rel=0.02) and t == pytest.approx(t0, rel=0.02)


def _cached(tmp_path, edit):
    """A copy of a shipped probe cache file under tmp_path, edited by `edit(dict)`."""
    import json
    src = P.probe_path("CF-Issa", 8, "sandwich_free")
    d = json.loads(src.read_text())
    edit(d)
    dst = P.probe_path("CF-Issa", 8, "sandwich_free", tmp_path)
    dst.write_text(json.dumps(d))
    return dst


@pytest.mark.parametrize("edit, field", [
    (lambda d: d.update(material="CF-Schulze"), "material"),
    (lambda d: d.update(resolution=12), "resolution"),
    (lambda d: d.pop("wrench"), "wrench"),
    (lambda d: d["pose"][3].__setitem__(2, float("nan")), "pose"),
    (lambda d: d["force_n"].pop(), "force_n"),
])
def test_an_unusable_cached_probe_is_named_not_fitted(tmp_path, edit, field):
    """A cache file that cannot be the probe's result (another material or resolution
    than its name says, a field missing, a non-finite or ragged history) is refused
    with the field named, before any fit."""
    from solver.errors import SpecimenError
    _cached(tmp_path, edit)
    with pytest.raises(SpecimenError) as exc:
        P.load("CF-Issa", 8, "sandwich_free", tmp_path)
    assert exc.value.field == field and "cached SPH probe" in str(exc.value)


def test_calibrate_refuses_a_corrupt_cache_and_writes_nothing(tmp_path):
    bad = P.probe_path("CF-Issa", 8, "sandwich_locked", tmp_path)
    bad.write_text("{ not json")
    out = tmp_path / "reduced.toml"
    r = _cli("calibrate", "--from-sph", "--cached-only", "--cache", str(tmp_path),
             "--out", str(out), "--quiet")
    assert r.returncode == 2 and "--cache" in r.stderr and bad.name in r.stderr
    assert "Traceback" not in r.stderr and not out.exists()


def test_run_takes_a_users_calibration_file_and_refuses_a_bad_one(tmp_path, capsys):
    """`calibrate --out FILE` is used by `run --calibration FILE`: another family's file,
    a newer format or a missing parameter is exit 2 naming --calibration; the flag with
    another specimen is an error; a good file is recorded in the run's metadata. The
    refusals go through the CLI's own entry point in this process (each is refused
    before any work); the good file runs once as a user runs it (a subprocess)."""
    from protocols import cli
    from solver.macro_element import shipped_path
    text = shipped_path("CF-Issa").read_text()
    cases = {"other.toml": text.replace('material = "CF-Issa"', 'material = "CF-Schulze"'),
             "newer.toml": text.replace("format = 1", "format = 2"),
             "missing.toml": "\n".join(l for l in text.splitlines()
                                       if not l.startswith("lever_m"))}
    for name, body in cases.items():
        (tmp_path / name).write_text(body)
        code = cli.main(["run", "fc", "--calibration", str(tmp_path / name), "--speedup", "100"])
        err = capsys.readouterr().err
        assert code == 2 and "--calibration" in err, (name, err)
        assert "Traceback" not in err
    code = cli.main(["run", "fc", "--specimen", "winkler", "--calibration",
                     str(tmp_path / "newer.toml")])
    assert code == 2 and "only with --specimen macro" in capsys.readouterr().err
    good = tmp_path / "mine.toml"
    good.write_text(text)
    out = tmp_path / "fc.h5"
    r = _cli("run", "fc", "--calibration", str(good), "--speedup", "100", "--out", str(out))
    assert r.returncode == 0, r.stderr
    from protocols.recording import metadata, open_run
    with open_run(out) as f:
        assert metadata(f)["specimen"]["calibration"] == str(good)


@pytest.mark.parametrize("probe, peak_tol", [("sandwich_free", AT_PEAK_TOL["sandwich_free"]),
                                              ("sandwich_xy_held", HELD_OUT_TOL)])
def test_shipped_issa_set_against_a_finer_sph_run(probe, peak_tol):
    """Held out by resolution: the shipped CF-Issa set (fitted at 8 per edge) against
    the sandwich pushes at 12 per edge (1728 particles, cached): within the held-out
    tolerance overall, and at 4 kN within the stated shares of the finer SPH's
    subsidence and tilt (all free: SPH 2.64 mm / 11.1 deg, element 3.10 / 11.0; x-y
    held, held out at both resolutions: SPH 2.51 / 12.2 at 3.9 kN, element 2.95 / 9.2)."""
    r12 = P.load("CF-Issa", 12, probe)
    assert r12 is not None and r12.particles == 12 ** 3
    params = load_params("CF-Issa")
    data = C.ProbeData.of(r12)
    assert C.rms(C.probe_residual(params.packed(), data)) < HELD_OUT_TOL
    cal = C.Calibration("CF-Issa", 12, params.values, {}, {}, [], "")
    peak = C.report(cal, {probe: r12}, forces_n=(0.97 * 4000.0,))["table"][0]
    assert peak["macro_subsidence_mm"] == pytest.approx(peak["sph_subsidence_mm"], rel=peak_tol)
    assert peak["macro_tilt_deg"] == pytest.approx(peak["sph_tilt_deg"], rel=peak_tol)


#: The 12-per-edge CF-Issa fit, shipped as data (not the default: see the README).
R12_FILE = (Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "calibration_r12"
            / "macro_CF-Issa_r12.toml")


def test_the_12_per_edge_issa_fit_reproduces_its_probes():
    """The file `calibrate --from-sph --resolution 12 --cached-only` wrote: its fitted
    probes within FIT_TOL and the held-out x-y-held push within HELD_OUT_TOL, the
    residuals the file states."""
    params = load_params("CF-Issa", R12_FILE)
    assert params.provenance["resolution_per_edge"] == 12
    for run in params.provenance["runs"]:
        name = run["probe"]
        data = C.ProbeData.of(P.load("CF-Issa", 12, name))
        v = C._uniform(params.values, name.split("_")[1]) if name.startswith("u_") else params.values
        r = C.rms(C.probe_residual(C.pack(v), data))
        assert r < (FIT_TOL if run["fitted"] else HELD_OUT_TOL), name
        key = name if run["fitted"] else f"held_out_{name}"
        assert r == pytest.approx(params.residual[key], abs=2e-5)


def test_a_collapsing_element_scores_the_full_residual_length():
    """The fit differences residual vectors: an element that collapses short of a
    probe's peak must give a vector as long as a full one, for every probe kind (it was
    three quantities' length for a uniform probe, which has one, and broke the fit)."""
    params, results = _probes("CF-Issa")
    weak = dict(params.values, weak_q0_n=1.0, weak_q1_n=1.0, weak_kp_n_per_m=1.0,
                strong_q0_n=1.0, strong_q1_n=1.0, strong_kp_n_per_m=1.0)
    for name, res in results.items():
        data = C.ProbeData.of(res)
        v = C._uniform(params.values, name.split("_")[1]) if name.startswith("u_") else params.values
        vw = C._uniform(weak, name.split("_")[1]) if name.startswith("u_") else weak
        full = C.probe_residual(C.pack(v), data)
        collapsed = C.probe_residual(C.pack(vw), data)
        assert np.all(collapsed == 10.0), name
        assert collapsed.shape == full.shape, name


@pytest.mark.parametrize("family", FAMILIES)
def test_a_fit_whose_element_stops_short_of_a_probe_is_refused(family, monkeypatch):
    """The shipped sets carry every cached probe at every recorded sample (denser than
    the fit's). When the element's force-driven solve stops short (its Newton finds no
    equilibrium at sample k, as a 12-per-edge trial fit did near 3 kN), check_reach
    names the probe and the force reached (the sample before k), so that calibrate
    writes nothing."""
    import dataclasses
    params, results = _probes(family)
    C.check_reach(params.values, results)
    real = C.simulate

    def short(mpar, probe):
        r = real(mpar, probe)
        if probe.name != "sandwich_free":
            return r
        return dataclasses.replace(r, done=int(np.argmax(probe.force >= 3000.0)))

    monkeypatch.setattr(C, "simulate", short)
    res = results["sandwich_free"]
    f = np.maximum(np.asarray(res.force_n), 0.0)
    reached = f[:int(np.argmax(f >= 3000.0))].max()
    with pytest.raises(C.FitFailed, match=rf"probe sandwich_free only to {reached / 1e3:.2f} kN "
                                          rf"of its {f.max() / 1e3:.2f} kN"):
        C.check_reach(params.values, results)
