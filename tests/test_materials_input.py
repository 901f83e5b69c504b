"""Bad material input: a MaterialError (ValueError) naming field, value and range."""
import math

import numpy as np
import pytest

from solver.materials import (CrushableFoam, HardeningCurve, LinearElastic, MaterialError,
                              load_toml, preset)
from solver.materials.bone import bone_from_bmd, bone_k, bone_modulus_pa
from solver.materials.single_element import drive

CURVE = HardeningCurve([0.0, 0.5], [5e6, 6e6])


def foam(**kw):
    args = dict(name="t", youngs_modulus_pa=200e6, poisson_ratio=0.3, density_kg_m3=320.0,
                k=1.0, hardening=CURVE)
    args.update(kw)
    return CrushableFoam(**args)


@pytest.mark.parametrize("field,value,allowed", [
    ("k", 3.0, "[0, 3)"), ("k", -0.1, "[0, 3)"),
    ("poisson_ratio", 0.5, "(-1, 0.5)"), ("poisson_ratio", -1.0, "(-1, 0.5)"),
    ("youngs_modulus_pa", 0.0, "(0, inf)"), ("youngs_modulus_pa", -5.0, "(0, inf)"),
    ("plastic_poisson_ratio", 0.6, "(-1, 0.5]"),
    ("k", math.nan, "a finite number"), ("density_kg_m3", math.nan, "a finite number"),
])
def test_foam_parameter_out_of_range(field, value, allowed):
    with pytest.raises(MaterialError) as e:
        foam(**{field: value})
    msg = str(e.value)
    assert field in msg and allowed in msg and repr(value) in msg
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize("ep,sig,field", [
    ([0.0, 0.2, 0.1], [1e6, 2e6, 3e6], "hardening.plastic_strain[2]"),
    ([0.0, 0.1, 0.1], [1e6, 2e6, 3e6], "hardening.plastic_strain[2]"),
    ([0.0, 0.1], [1e6, -2e6], "hardening.stress[1]"),
    ([0.0, math.nan], [1e6, 2e6], "hardening.plastic_strain[1]"),
    ([0.0, 0.1], [0.0, 2e6], "hardening.stress[0]"),
])
def test_bad_hardening_tables(ep, sig, field):
    with pytest.raises(MaterialError, match=field.replace("[", r"\[").replace("]", r"\]")):
        HardeningCurve(ep, sig)


def test_unknown_preset_lists_names():
    with pytest.raises(MaterialError, match="CF-Issa-20"):
        preset("CF-Issa-25")


def test_unreadable_and_malformed_csv(tmp_path):
    with pytest.raises(MaterialError, match="readable"):
        HardeningCurve.from_csv(tmp_path / "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("plastic_strain,stress_mpa\n0,5\n0.1,abc\n")
    with pytest.raises(MaterialError, match="bad.csv:3"):
        HardeningCurve.from_csv(bad)


def test_csv_curve_and_toml_material(tmp_path):
    (tmp_path / "curve.csv").write_text("plastic_strain,stress_mpa\n0,5\n0.2,5.5\n0.5,9\n")
    (tmp_path / "m.toml").write_text(
        '[my-foam]\nmodel = "crushable_foam"\nyoungs_modulus_mpa = 150\npoisson_ratio = 0.3\n'
        'k = 1.1\ndensity_kg_m3 = 300\nhardening_csv = "curve.csv"\n')
    m = load_toml(tmp_path / "m.toml")["my-foam"]
    assert m.hardening.yield_pa == 5e6
    assert drive(m, "uniaxial", 0.1, 50).first_yield_pa == pytest.approx(5e6, rel=1e-9)
    (tmp_path / "typo.toml").write_text('[x]\nmodel = "linear_elastic"\nyoungs_modulus_mpa = 1\n'
                                        'poisson_ratio = 0.2\ndensity_kg_m3 = 1\nyield = 3\n')
    with pytest.raises(MaterialError, match="yield"):
        load_toml(tmp_path / "typo.toml")


def test_elastic_validation():
    with pytest.raises(MaterialError, match="density_kg_m3"):
        LinearElastic(name="m", youngs_modulus_pa=1e6, poisson_ratio=0.2, density_kg_m3=0.0)


def test_bone_power_laws_follow_table_3_2():
    # Table 3.2 k values for BMD 0.026-0.187 follow k = 1.63 BMD^+0.162 (to 0.003).
    for name in ("SB-CF-26", "SB-CF-62", "SB-CF-102", "SB-CF-187"):
        m = preset(name)
        bmd = float(name.split("-")[-1]) / 1000
        assert bone_k(bmd) == pytest.approx(m.k, abs=0.004)
        assert abs(bone_k(bmd, -1) - m.k) > 0.3  # the printed sign does not
    b = bone_from_bmd(0.1)
    assert b.youngs_modulus_pa == pytest.approx(2131e6 * 0.1 ** 1.128)
    assert b.plastic_poisson_ratio == pytest.approx((3 - b.k ** 2) / 6)
    assert bone_modulus_pa(0.207) == pytest.approx(2131e6 * 0.207 ** 1.128)
    with pytest.raises(MaterialError, match="bmd_g_cc"):
        bone_from_bmd(0.5)


def test_single_element_path_validation():
    with pytest.raises(MaterialError, match="path"):
        drive(preset("marrow"), "biaxial", 0.1)
    with pytest.raises(MaterialError, match="steps"):
        drive(preset("marrow"), "uniaxial", 0.1, 0)
    assert np.isfinite(drive(preset("marrow"), "shear", 0.1, 5).stress_pa).all()
