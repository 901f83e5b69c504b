"""Bad input raises a ValueError subclass naming field, value and allowed range,
before any work is done."""
import pytest

from solver.materials import MaterialError, preset
from solver.sph import Numerics, Simulation, Wall, block, flat_punch, indentation_prism


@pytest.mark.parametrize("call, field", [
    (lambda: indentation_prism(8, material="no-such-bone"), "material"),
    (lambda: indentation_prism(0), "resolution"),
    (lambda: indentation_prism(-3), "resolution"),
    (lambda: indentation_prism(8.5), "resolution"),
    (lambda: indentation_prism(8, marrow_fraction=1.5), "marrow_fraction"),
    (lambda: indentation_prism(8, seed=-1), "seed"),
    (lambda: block((0.0, 1e-3, 1e-3), 4, [preset("marrow")]), "size[0]"),
    (lambda: block((1e-3,) * 3, 4, [preset("marrow")], walls="six"), "walls"),
    (lambda: Numerics.from_defaults(cfl=0.0), "cfl"),
    (lambda: Numerics.from_defaults(no_such_key=1.0), "no_such_key"),
    (lambda: Wall((0, 0, 0), (0, 0, 0)), "wall.normal"),
    (lambda: Wall((0, 0, 0), (0, 0, 1), friction=-0.1), "wall.friction"),
    (lambda: flat_punch((0, 0, 0), diameter=-5e-3), "flat_punch.diameter"),
])
def test_bad_input_names_field_value_and_range(call, field):
    with pytest.raises(ValueError) as info:
        call()
    err = info.value
    assert isinstance(err, MaterialError)
    assert err.field == field
    assert err.allowed and "allowed" in str(err)


def test_bad_simulation_arguments():
    m = block((2e-3,) * 3, 4, [preset("marrow")])
    with pytest.raises(ValueError, match="damping_per_s"):
        Simulation(m.particles, m.table, damping_per_s=-1.0)
    with pytest.raises(ValueError, match="dt"):
        Simulation(m.particles, m.table, dt=0.0)
