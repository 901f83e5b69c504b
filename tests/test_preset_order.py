"""benchmarks/preset_order.py sets each preset's forces beside the inputs that should order
them: the numbers are Table 3.2's and the bone module's yield strain (0.84 % of E)."""
import pytest

from benchmarks import preset_order as po


def test_the_inputs_beside_the_forces_are_table_3_2_s():
    hi, lo = po.material_inputs("SB-CF-187"), po.material_inputs("SB-CF-207")
    assert (hi["bmd_g_cc"], hi["youngs_modulus_mpa"], hi["k"]) == (0.187, 195.283, 1.242)
    # sigma_c = 0.0084 E, p_c = sigma_c / k: SB-CF-207 is weaker in both, most under pressure
    assert lo["yield_mpa"] == pytest.approx(0.0084 * 180.473, rel=1e-12)
    assert lo["hydrostatic_yield_mpa"] == pytest.approx(0.0084 * 180.473 / 1.589, rel=1e-12)
    assert lo["hydrostatic_yield_mpa"] / hi["hydrostatic_yield_mpa"] == pytest.approx(0.722, abs=1e-3)


def test_sb_mpk_has_no_bmd_and_no_pressure_dependence():
    m = po.material_inputs("SB-MPK")
    assert (m["bmd_g_cc"], m["k"], m["hydrostatic_yield_mpa"]) == ("", "", "")
    assert (m["youngs_modulus_mpa"], m["yield_mpa"]) == (442.0, 2.83)
