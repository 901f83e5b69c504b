"""The depth cross-section figure (solver/sph/output.py plot_depth_sections): a particle
of the section's layer that has been squeezed out of the plane, round the punch, is
drawn as having left the section, not as a particle inside the punch's outline.

The case is the one the 18 % bone mix showed at 10 mm under the flat tip at 6 per
10 mm (benchmarks/results/marrow_contact_s7.json): no particle's centre inside the
punch, yet four marrow particles of the layer y = -0.83 mm drawn inside its outline,
all of them 3.3-4.1 mm out of the plane."""
import numpy as np
import pytest

from solver.sph import output
from solver.sph.bodies import flat_punch
from solver.sph.output import DepthSnapshot, left_the_section
from solver.sph.shapes import shape_sdf

DX = 10e-3 / 6                                   # m: 6 per 10 mm
LAYER = -0.5 * DX                                # the layer nearest y = 0


def snapshot(x, depth, punch):
    n = x.shape[0]
    f = {"position": x, "density": np.full(n, 312.0), "plastic_strain": np.zeros(n),
         "material_id": np.ones(n, dtype=np.int64)}
    return DepthSnapshot(depth, 0.0, 0, f, DX, punch)


def test_a_particle_squeezed_out_of_the_plane_is_drawn_as_having_left_it(tmp_path, monkeypatch):
    punch = flat_punch((0.0, 0.0, -10e-3))        # face at z = -10 mm, radius 2.5 mm
    start = np.array([[0.5e-3, LAYER, -10.8e-3],   # stays in the plane, under the face
                      [1.0e-3, LAYER, -9.0e-3]])   # will be beside the punch, out of plane
    now = start.copy()
    now[1, 1] = LAYER - 3.3e-3                     # 3.3 mm out of the plane: |y| 4.1 mm
    inside = [shape_sdf(punch.shape, punch.par, *(p - punch.position))[0] for p in
              (now[1] * [1, 0, 1] + [0, LAYER, 0], now[1])]
    assert inside[0] < 0.0 < inside[1]     # in the layer's outline at its x, z; really beside
    assert list(left_the_section(now[:, 1], LAYER, DX)) == [False, True]

    figs = []
    monkeypatch.setattr(output, "_save", lambda fig, path: figs.append(fig) or path)
    output.plot_depth_sections([snapshot(start, 0.0, punch), snapshot(now, 10e-3, punch)],
                               tmp_path / "s.png")
    ax = figs[0].axes[1]                            # density row, 10 mm panel
    hollow = [c for c in ax.collections if c.get_label().startswith("moved out of the section")]
    assert len(hollow) == 1
    assert np.asarray(hollow[0].get_offsets()) == pytest.approx(np.array([[1.0, -9.0]]))
    filled = [c for c in ax.collections if c.get_label() == "particles in the section"]
    assert np.asarray(filled[0].get_offsets()) == pytest.approx(np.array([[0.5, -10.8]]))
    # at 0 mm nothing has moved: both drawn in the section, none hollow
    ax0 = figs[0].axes[0]
    assert not [c for c in ax0.collections if c.get_label().startswith("moved out")]
