"""benchmarks/mpk_failure.py: the no-failure variant is SB-MPK less its failure strain and
nothing else, and the failed-point counts are read at each ramp's end and hold's end."""
from benchmarks import mpk_failure as mf
from solver.materials.library import preset, resolve


def test_the_no_failure_variant_is_sb_mpk_without_its_failure_strain(tmp_path):
    assert mf.material_for("failure", tmp_path) == "SB-MPK"
    same, base = resolve(mf.material_for("no-failure", tmp_path)), preset("SB-MPK")
    assert base.failure_strain == 0.095 and same.failure_strain is None
    # the elastic and hardening inputs are the preset's to the bit: only erosion differs
    for name in ("youngs_modulus_pa", "poisson_ratio", "density_kg_m3", "yield_pa",
                 "tangent_modulus_pa"):
        assert getattr(same, name) == getattr(base, name), name


def test_failed_counts_at_the_ramp_and_hold_ends():
    # two 2 mm increments, each ramp sampled to its end and then held there
    depth = [0.0, 1e-3, 2e-3, 2e-3, 2e-3, 3e-3, 4e-3, 4e-3]
    failed = [0, 1, 3, 4, 6, 7, 9, 12]
    assert mf.failed_at_increments(depth, failed) == [(3, 6), (9, 12)]
