"""The SPH specimen behind the seam: the foam sandwich and the rigid cage, as a tangent proxy.

The rig's 1 kHz tick loop cannot afford an SPH solve per tick, and need not: the
SPH answer only changes when the cage has moved. So the tick loop sees a tangent
proxy (solver/proxy.py: committed cage pose P0, the SPH wrench W0 there, a 6x6
tangent K, a trust region) and asks for a re-solve (STATUS_RESOLVE) once the cage
pose leaves the region. `SphFoam.resolve` then drives the SPH cage (a prescribed
rigid body, solver/sph/bodies.py) from where it is to the committed pose at a
quasi-static pace (a fraction of the foam's P-wave speed, as the solver's own
drivers do), holds it until the contact wrench and the kinetic/internal energy
ratio have settled, and writes the new P0, W0 and a symmetric secant update of K
(`secant_update`).
The wrench jump at each re-solve (SPH wrench minus the proxy's extrapolation) is
the proxy's error estimate: the trust region halves when the jump exceeds
`jump_tolerance` of the load, and grows by half when it stays below a quarter of it
(`grow_within_settle`: or within the settle tolerance).

The cage's pose is what the fixture coupling makes it (solver/dispatch.py): under
the FC weld the rig pose, under the BSJ joint the pose the joint's moment balance
gives on the proxy; the SPH then answers at exactly that pose. Lengths m, angles
rad, forces N, SI throughout; the cage's bottom-face centre relative to its
zero-load position on the foam's top surface (z = 0, the SPH rig frame).

Fields for output: density, plastic strain and positions at snapshots: whenever
the rig asks for the specimen's state (the plan's reference/peak/end snapshots)
and each time the axial load passes a whole kN (`snapshots`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from solver.codes import (FOAM_PROXY, NX_STATE, X_FAILED, X_K, X_P0, X_TRUST_F, X_TRUST_R,
                          X_TRUST_T, X_W0)
from solver.errors import SpecimenError
from solver.fixtures import FixtureCoupling
from solver.materials import foam_pair
from solver.registry import register
from solver.specimen import Specimen

from .bodies import cage, rotation_exp, rotation_log
from .contact import particle_radius
from .drivers import DAMPING_RATIO, SPEED_FRACTION, effective_wave_speed, quasi_static_damping
from .errors import SimulationError
from .geometry import foam_sandwich
from .integrator import Simulation
from .numerics import MOMENTUM_FORMS, Numerics
from .output import fields as sph_fields
from .shapes import shape_sdf

#: Particles per edge the rig's SPH specimen takes: below 6 the 12 mm side of the
#: cage spans fewer than 3 particles; the upper end is then set by memory.
RESOLUTION_RANGE = (6, 256)
#: Cube edges the fixture's tube holds (m): the tested 22.4 mm cube and the study's
#: 25.4 mm FE cube (within 0.05 mm).
EDGES_M = (22.4e-3, 25.4e-3)
CAGE_SIZE_M = (16e-3, 12e-3, 10e-3)
CAGE_DENSITY_KG_M3 = 4430.0          # Ti-6Al-4V
#: Memory per particle (bytes) of a Simulation with its neighbour list (~80
#: neighbours, int64), ghosts, checkpoint copy and work arrays: measured ~2.6 kB at
#: 16^3 and 24^3 (RSS growth over particle count), rounded up.
BYTES_PER_PARTICLE = 4096
#: Lever (m) that puts rotations on the scale of translations (the cage's half
#: length): secant updates and move lengths use translation + LEVER x rotation.
LEVER_M = 8e-3
#: SphOptions.predictor's values.
PREDICTORS = ("none", "increment", "rigid")
#: The "increment" predictor acts only where this move and the last one point the
#: same way (cosine of the lever-scaled moves at least this) and the move is at most
#: PREDICT_MAX_SCALE times the last one: elsewhere the last increment says little.
PREDICT_MIN_COSINE = 0.8
PREDICT_MAX_SCALE = 3.0


@dataclass(frozen=True)
class SphOptions:
    """Options of the SPH specimen (SI). Defaults are documented choices, see the fields."""

    resolution: int = 12                 # particles per cube edge
    edge_m: float = 22.4e-3              # cube edge: 22.4e-3 (tested) or 25.4e-3 (study's FE)
    weak_side: str = "-x"                # where the 20 PCF half is
    friction: float = 0.15               # foam-cage and foam-wall friction
    trust_m: float = 50e-6               # initial trust radius in translation (m)
    trust_rad: float = 6e-3              # initial trust radius in rotation (rad, 0.34 deg;
                                         # = trust_m / LEVER_M: the same edge travel)
    trust_min_m: float = 10e-6           # the region never shrinks below / grows above
    trust_max_m: float = 200e-6
    trust_force_fraction: float = 0.15   # re-solve once the proxy's force has changed by
                                         # this share of max(|F0|, jump_floor_n)
    trust_force_max_fraction: float = 0.4    # above trust_force_fraction (with `adapt`):
                                         # that share is sized with the region (the
                                         # same factor) up to this: fewer re-solves
                                         # where the jumps are small (elastic range)
    adapt: bool = True                   # size the region by the wrench jumps
    jump_tolerance: float = 0.02         # of the load scale (`load_scale`)
    grow_within_settle: bool = False     # grow the region also when the jump is within
                                         # the settle tolerance (the SPH answer's own
                                         # accuracy), not only below a quarter of
                                         # jump_tolerance (0.5 % of the load, half the
                                         # settle noise, so at low load the region never
                                         # grows: every re-solve moves the force 1.5-3 N).
                                         # On: 7-16 % fewer SPH steps at 6 and 8 per edge,
                                         # but FC 8 moves 4-7 % at 2-3 kN and BSJ 8's snap
                                         # comes after 3 kN, outside the trust-region
                                         # test's 3 % (benchmarks/results/sph_steps_ab_s5.json)
    jump_floor_n: float = 50.0
    trust_force_floor_n: float = 0.0     # the force region (N) never shrinks below this
                                         # (0: off, as before). At the floor load the jumps
                                         # are the SPH answer's own noise (settle tolerance
                                         # 1 % of 50 N = 0.5 N against the 1 N a jump may
                                         # have), so the region ratchets down to 1.5 N and
                                         # the toe below 100 N took 35 of FC 20's 161
                                         # re-solves at 2-3 N each. 7.5 N (its initial size
                                         # there) at 8 per edge: FC -3.6 % steps, the same
                                         # answer; BSJ -19 %, but its 2 kN subsidence -3.7 %
                                         # and post-collapse tilt 1.58 -> 1.92 deg: kept off
                                         # (benchmarks/results/sph_toe_ab_8.json)
    scale_from_peak: bool = True         # once the load has fallen below unload_share of
    unload_share: float = 0.4            # the largest |Fz| the SPH has answered, the jump,
                                         # force-region and settle tolerances are shares
                                         # of that peak, not of the current load: an error
                                         # bound in the run's own full scale, as a load
                                         # cell's accuracy is stated. SOP 13's spring-back
                                         # re-solved every 10-40 um on the falling current
                                         # load. Above the share (every ramp: its re-solves
                                         # dip to 0.56-0.74 of the running peak under force
                                         # control, the tilt snap and the BSJ collapse) the
                                         # tolerances stay on the current load: the peak
                                         # there moved FC 6/edge's 4 kN figures by 4 %
    speed_fraction: float = SPEED_FRACTION   # cage pace between resolves / P-wave speed
    damping_ratio: float = DAMPING_RATIO     # particle damping while the cage moves
    settle_damping_ratio: float = DAMPING_RATIO  # ... and while it is held (of critical,
                                         # lowest column mode): only how fast the hold
                                         # settles, not where (1.0: 6 % more steps at
                                         # 6/edge, sph_speed_6.json)
    kinetic_damping: bool = False        # in the hold, zero the particle velocities at
                                         # each kinetic-energy peak (dynamic relaxation;
                                         # 7 % more steps at 6/edge, sph_speed_6.json)
    settle_window_transits: float = 0.5  # wrench averaged over half a P-wave transit:
                                         # 28 % fewer SPH steps than one transit (FC
                                         # SOP, 6/edge), the curves within the spread
                                         # of the pacing options (benchmarks/results/
                                         # sph_speed_6.json)
    settle_max_windows: int = 8          # the hold's answer at this window at the latest.
                                         # 3 (the default test's median stop): the same
                                         # hold phase at every re-solve, so the hold's
                                         # ~1 % error no longer jumps between windows 3-5
                                         # and the toe's wrench jumps halve (0.62 -> 0.24
                                         # of the tolerance). FC 8 -10.6 % steps, the same
                                         # answer; FC 12 -24.5 % (the toe's share grows
                                         # with resolution), but its 3 kN tilt -5.2 %
                                         # (allowed 5 % + 0.01 deg; main's own trust_m
                                         # 25 um moves it +7.1 %); BSJ 8 -23 %, but 3-4
                                         # kN subsidence +4 % (BSJ 12 -40 %, -6.7 %): kept at 8.
                                         # 2: FC 8's 2 kN tilt -9 %; 4: BSJ 8 +20 % steps
                                         # (benchmarks/results/sph_settle_cap_ab_s9.json)
    move_window: bool = False            # the mean wrench over the move's last window is
                                         # the first one the hold's windows are compared
                                         # with (a move shorter than a window: none), so
                                         # a re-solve whose wrench does not change when
                                         # the cage stops settles after one window. Off:
                                         # FC 6/edge whole SOP 2 % fewer steps, the same
                                         # 1-4 kN figures (benchmarks/results/sph_speed_ab/):
                                         # the crushing foam's hold rarely matches its move
    settle_tolerance: float = 0.01       # window-to-window change, of max(|F|, jump_floor_n);
                                         # the next change is ~1/4 of it (geometric decay)
    ke_ratio_max: float = 0.05           # settled only below this kinetic/internal ratio
    free_flight: bool = True             # out of contact (no particle within its contact
                                         # radius of the cage, after a settled re-solve) the
                                         # answer is exactly zero: move the cage without SPH
                                         # time while it stays clear (`cage_clearance`)
    cage_edge_radius_m: float = 0.0      # the cage's edges and corners rounded (0: sharp;
                                         # machined cages 0.2-1 mm; the study's factor)
    predictor: str = "none"              # at a re-solve, give the foam's particles the
                                         # displacement the last settled re-solve's
                                         # particle increment predicts for this cage move
                                         # ("increment": that increment scaled by the
                                         # move's projection on the last move, as a
                                         # velocity over the move, taken out again at
                                         # its end), so the hold starts nearer the new
                                         # equilibrium; "rigid": the cage's rigid motion,
                                         # blended out linearly with depth to the bottom
                                         # wall and with distance outside the cage's
                                         # footprint (over a quarter edge); "none": the
                                         # foam starts at rest
    momentum_form: str = "mass"          # the pair force between particles of unequal
                                         # mass (solver/sph/defaults.toml): "mass" or
                                         # "volume" (Hu & Adams). The two foams differ
                                         # in density 1.5x; FC 8 to the peak: 4 kN
                                         # figures within 0.7 % / 3 % of each other
                                         # (benchmarks/results/sph_momentum_form_ab_8.json);
                                         # "consistent": the energy-consistent form


def check_options(o: SphOptions) -> None:
    """Named errors before anything is allocated (CLI flags in the field names)."""
    lo, hi = RESOLUTION_RANGE
    r = o.resolution
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or not lo <= r <= hi:
        raise SpecimenError("--resolution", r, f"an integer in [{lo}, {hi}] particles per edge")
    if not any(abs(o.edge_m - e) <= 0.05e-3 for e in EDGES_M):
        raise SpecimenError("--edge-mm", round(o.edge_m * 1e3, 3),
                            " | ".join(f"{e * 1e3:g}" for e in EDGES_M)
                            + " (the cubes the fixture's tube holds)")
    need = memory_needed_bytes(r)
    have = available_memory_bytes()
    if have is not None and need > 0.8 * have:
        raise SpecimenError("--resolution", r,
                            f"a count that fits in memory: {r}^3 = {r ** 3} particles need "
                            f"~{need / 2 ** 30:.1f} GiB, {have / 2 ** 30:.1f} GiB available")
    for name, v in (("trust_m", o.trust_m), ("trust_rad", o.trust_rad),
                    ("trust_min_m", o.trust_min_m), ("trust_max_m", o.trust_max_m),
                    ("speed_fraction", o.speed_fraction), ("jump_tolerance", o.jump_tolerance)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise SpecimenError(f"sph.{name}", v, "a finite number > 0")
    if not (isinstance(o.trust_force_floor_n, (int, float)) and math.isfinite(o.trust_force_floor_n)
            and o.trust_force_floor_n >= 0.0):
        raise SpecimenError("sph.trust_force_floor_n", o.trust_force_floor_n, "a finite force >= 0 N")
    m = o.settle_max_windows
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 2:
        # the settle test compares two window means: one window would answer the
        # move's transient, none a zero wrench
        raise SpecimenError("sph.settle_max_windows", m, "an integer >= 2 (windows)")
    if not (isinstance(o.unload_share, (int, float)) and 0.0 < o.unload_share <= 1.0):
        raise SpecimenError("sph.unload_share", o.unload_share, "(0, 1] of the peak load")
    if not o.trust_min_m <= o.trust_m <= o.trust_max_m:
        raise SpecimenError("sph.trust_m", o.trust_m, f"[{o.trust_min_m:g}, {o.trust_max_m:g}] m")
    if o.predictor not in PREDICTORS:
        raise SpecimenError("sph.predictor", o.predictor, " | ".join(PREDICTORS))
    if o.momentum_form not in MOMENTUM_FORMS:
        raise SpecimenError("--momentum-form", o.momentum_form, " | ".join(MOMENTUM_FORMS))
    r_max = 0.49 * min(CAGE_SIZE_M)
    if not (isinstance(o.cage_edge_radius_m, (int, float)) and 0.0 <= o.cage_edge_radius_m <= r_max):
        raise SpecimenError("sph.cage_edge_radius_m", o.cage_edge_radius_m, f"[0, {r_max:g}] m")


def memory_needed_bytes(resolution: int) -> int:
    return int(resolution) ** 3 * BYTES_PER_PARTICLE


def available_memory_bytes() -> int | None:
    """MemAvailable of /proc/meminfo (bytes), None where there is none."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def initial_tangent(weak, strong, edge_m: float) -> np.ndarray:
    """A first 6x6 tangent (SI) for the proxy before any SPH answer: confined columns
    of each half under the cage footprint (axial, tilt), shear of the foam depth
    (lateral, torsion). Only a starting guess: the secant updates replace it along
    every direction the cage moves."""
    a, b, _ = CAGE_SIZE_M
    area = a * b
    m_mean = 0.5 * (weak.p_wave_modulus_pa + strong.p_wave_modulus_pa)
    g_mean = 0.5 * (weak.shear_modulus_pa + strong.shear_modulus_pa)
    K = np.zeros((6, 6))
    K[0, 0] = K[1, 1] = g_mean * area / edge_m
    K[2, 2] = m_mean * area / edge_m
    K[3, 3] = m_mean * a * b ** 3 / 12.0 / edge_m
    K[4, 4] = m_mean * b * a ** 3 / 12.0 / edge_m
    K[5, 5] = g_mean * area * (a * a + b * b) / 12.0 / edge_m
    return K


#: Eigenvalues of the (lever-scaled, symmetric) tangent below this share of its
#: largest are lifted to it: a stable foam's stiffness is positive definite, and a
#: negative mode would make the proxy's extrapolation (and the BSJ joint's moment
#: balance on it) run away; softening shows in the re-solves' wrench jumps instead.
TANGENT_FLOOR = 1e-3


def secant_update(K: np.ndarray, s: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Powell-symmetric-Broyden update of the 6x6 tangent K (-dW/dpose, SI) for the
    step s (m, rad) that changed the wrench by -y (N, N.m): afterwards K s = y exactly,
    K stays symmetric in lever-scaled coordinates (pose: translation, LEVER_M x
    rotation; wrench: force, moment / LEVER_M: all N/m), and positive definite
    (TANGENT_FLOOR), unless the floor had to lift a mode.

    Why not the plain (rank-one) Broyden update: with the BSJ joint the cage's steps
    are correlated (z, x and the tilt move together), and the unsymmetric update
    put lateral-force changes into dFx/dz (7.7e6 N/m, against its transpose 2e4) and
    made K_zz negative after the tilt snap: the joint's Newton then found no
    equilibrium and the run aborted (notes/bsj_sph_failure.md)."""
    d = np.array([1.0, 1.0, 1.0, LEVER_M, LEVER_M, LEVER_M])
    ss = s * d
    n2 = float(ss @ ss)
    if not n2 > 0.0:
        return K
    Ks = K / d[:, None] / d[None, :]
    r = y / d - Ks @ ss
    Ks = Ks + (np.outer(r, ss) + np.outer(ss, r)) / n2 - float(ss @ r) * np.outer(ss, ss) / n2 ** 2
    Ks = 0.5 * (Ks + Ks.T)
    lam, V = np.linalg.eigh(Ks)
    floor = TANGENT_FLOOR * float(lam.max())
    if lam.max() > 0.0 and lam.min() < floor:
        Ks = (V * np.maximum(lam, floor)) @ V.T
    return Ks * d[:, None] * d[None, :]


@njit(cache=True)
def cage_clearance(x, dx0, kind, par, pos, rot) -> float:
    """Smallest gap (m) between the cage surface and any particle's contact radius
    with the cage at (pos, rot): > 0 means no particle touches it (the contact law's
    own test, solver/sph/bodies.py body_contacts)."""
    best = math.inf
    for i in range(x.shape[0]):
        d0 = x[i, 0] - pos[0]
        d1 = x[i, 1] - pos[1]
        d2 = x[i, 2] - pos[2]
        p0 = rot[0, 0] * d0 + rot[1, 0] * d1 + rot[2, 0] * d2
        p1 = rot[0, 1] * d0 + rot[1, 1] * d1 + rot[2, 1] * d2
        p2 = rot[0, 2] * d0 + rot[1, 2] * d1 + rot[2, 2] * d2
        phi = shape_sdf(kind, par, p0, p1, p2)[0]
        best = min(best, phi - particle_radius(dx0[i]))
    return best


def region_use(block: np.ndarray, pose: np.ndarray, predicted: np.ndarray) -> tuple:
    """(translation / X_TRUST_T, rotation / X_TRUST_R, force change / X_TRUST_F) of the
    cage `pose` (m, rad) and the proxy's `predicted` wrench (N, N.m) there against the
    proxy block's region (solver/proxy.py's tests; a zero force region: 0)."""
    d = pose - block[X_P0:X_P0 + 6]
    df = float(np.linalg.norm(predicted[:3] - block[X_W0:X_W0 + 3]))
    tf = float(block[X_TRUST_F])
    return (float(np.linalg.norm(d[:3]) / block[X_TRUST_T]),
            float(np.linalg.norm(d[3:]) / block[X_TRUST_R]), df / tf if tf > 0.0 else 0.0)


@dataclass
class ResolveRecord:
    """One re-solve: the cage pose (m, rad), the SPH wrench (N, N.m), the proxy's
    wrench jump there (N, N.m), SPH steps (of which `settle_steps` held the cage
    still), settle windows and the KE ratio."""

    pose: np.ndarray
    wrench: np.ndarray
    jump: np.ndarray
    steps: int
    windows: int
    ke_ratio: float
    wall_s: float
    settle_steps: int = 0
    predictor_scale: float = 0.0         # the last increment's share given to the foam (-)
    # how far the committed pose had gone through the proxy's region when it asked for
    # this re-solve: translation / X_TRUST_T, rotation / X_TRUST_R, force change /
    # X_TRUST_F (the one >= 1 is the test that bounded the region; all < 1: the rig
    # asked for it, e.g. at a segment's end)
    region_use: tuple = (0.0, 0.0, 0.0)
    trust_m: float = 0.0                 # the translation radius X_TRUST_T then (m)


@dataclass
class FieldSnapshot:
    label: str
    force_n: float
    cage_pose: np.ndarray
    fields: dict = field(default_factory=dict)


class SphFoam:
    """The SPH foam sandwich and cage as a host-solved foam model (FOAM_PROXY)."""

    name = "sph"
    kind = FOAM_PROXY

    def __init__(self, family: str = "CF-Issa", options: SphOptions | None = None,
                 pair=None, model_factory=None):
        """pair: (weak, strong) materials in place of the family's, and
        model_factory(options) -> Model: the foam block in place of foam_sandwich (its
        own materials, layout and wall friction; options.friction is then the cage's
        only). Both are for the sensitivity study's varied foams (protocols/study_rig.py)."""
        self.options = o = options or SphOptions()
        check_options(o)
        self.family = family
        self.weak, self.strong = pair if pair is not None else foam_pair(family)
        self._model_factory = model_factory
        self.K0 = initial_tangent(self.weak, self.strong, o.edge_m)
        self.on_resolve = None            # callback(SphFoam, ResolveRecord) for progress
        self._build()

    # ------------------------------------------------------------ set-up
    def _build(self) -> None:
        o = self.options
        model = self._model_factory(o) if self._model_factory is not None else \
            foam_sandwich(o.resolution, self.family, o.edge_m, o.weak_side, friction=o.friction)
        a, b, h = CAGE_SIZE_M
        mass = CAGE_DENSITY_KG_M3 * a * b * h
        self._from = np.zeros(6)          # SPH cage pose at the start of the current move
        self._to = np.zeros(6)
        self._held_pose = None            # (bytes of _to, position, rotation) of the hold
        self._t0 = 0.0
        self._t1 = 0.0
        self.body = cage((0.0, 0.0, 0.0), size=CAGE_SIZE_M, friction=o.friction,
                         edge_radius=o.cage_edge_radius_m,
                         motion="prescribed", mass=mass, path=self._path)
        self.model = model
        self.sim = Simulation(model.particles, model.table, walls=model.walls, bodies=[self.body],
                              domain=model.domain,
                              numerics=Numerics.from_defaults(momentum_form=o.momentum_form),
                              damping_per_s=quasi_static_damping(model, o.damping_ratio))
        self.move_damping_per_s = self.sim.damping_per_s
        self.hold_damping_per_s = quasi_static_damping(model, o.settle_damping_ratio)
        self.wave_speed = effective_wave_speed(model)
        self.transit_s = o.edge_m / self.wave_speed
        self.records: list[ResolveRecord] = []
        self.snapshots: list[FieldSnapshot] = []
        self.diagnosis = ""
        self.max_ke_ratio = 0.0
        self.wall_s = 0.0
        self._next_kn = 1
        self._state_calls = 0
        self._settle_from = 0
        self._peak_n = 0.0                # largest |Fz| (N) a re-solve has answered
        self._force_fraction = self.options.trust_force_fraction
        # out of contact: the last in-contact tangent and trust radii, kept for the
        # re-solve that meets the foam again (None while in contact)
        self._free = None
        # the predictor: particle positions by pid after the last settled in-contact
        # re-solve and the cage pose there; the particle increment and cage move (m, rad)
        # from the one before
        self._settled = None
        self._increment = None
        self._predicted = 0.0
        self._region_use = (0.0, 0.0, 0.0)
        self._trust_m = 0.0
        self._x_mean = None               # the last hold window's mean positions, by pid

    def _path(self, t: float):
        """Prescribed cage pose at SPH time t: linear from _from to _to over [_t0, _t1]."""
        if t >= self._t1 or self._t1 <= self._t0:
            # the hold: the same pose every step, its rotation matrix computed once
            key = self._to.tobytes()
            if self._held_pose is None or self._held_pose[0] != key:
                self._held_pose = (key, self._to[:3].copy(), rotation_exp(self._to[3:]))
            return self._held_pose[1].copy(), self._held_pose[2].copy()
        else:
            f = max(0.0, (t - self._t0) / (self._t1 - self._t0))
            p = self._from + f * (self._to - self._from)
        return p[:3].copy(), rotation_exp(p[3:])

    @property
    def particles(self) -> int:
        return int(self.sim.p.n)

    @property
    def sph_steps(self) -> int:
        return int(self.sim.steps)

    @property
    def weak_side(self) -> int:
        return -1 if self.options.weak_side == "-x" else 1

    # ------------------------------------------------------------ seam
    def parameters(self) -> np.ndarray:
        return np.zeros(0)

    def initial_state(self) -> np.ndarray:
        b = np.zeros(NX_STATE)
        b[X_K:X_K + 36] = self.K0.ravel()
        b[X_TRUST_T] = self.options.trust_m
        b[X_TRUST_R] = self.options.trust_rad
        b[X_TRUST_F] = self.options.trust_force_fraction * self.options.jump_floor_n
        return b

    def reset(self, block: np.ndarray) -> None:
        """A fresh specimen (the rig mounts it): rebuild the SPH only if it was used."""
        if self.sim.steps:
            self._build()
        block[:] = self.initial_state()

    def resolve(self, block: np.ndarray, cage_pose: np.ndarray) -> None:
        """Re-equilibrate the SPH at `cage_pose` and rewrite the proxy block (X_*)."""
        if block[X_FAILED]:
            return
        o = self.options
        t_wall = time.perf_counter()
        p_old = block[X_P0:X_P0 + 6].copy()
        w_old = block[X_W0:X_W0 + 6].copy()
        K = block[X_K:X_K + 36].reshape(6, 6).copy()
        predicted = w_old - K @ (cage_pose - p_old)
        self._region_use = region_use(block, cage_pose, predicted)
        self._trust_m = float(block[X_TRUST_T])
        steps0 = self.sim.steps
        reentry = self._free is not None
        if reentry:
            clear = self._clearance(cage_pose)
            if clear > 0.0:
                # still clear of the foam: no particle can touch the cage at this pose,
                # so the quasi-static answer is zero; no SPH time passes
                self._place(cage_pose)
                self._fly(block, cage_pose, clear)
                self._notify(self._record(cage_pose, np.zeros(6), -predicted, 0, 0, 0.0, t_wall))
                return
            # back in contact: start from the last in-contact tangent and region (a
            # secant across the free flight would mix the gap into the stiffness)
            K, trust_t, trust_r = self._free
            block[X_TRUST_T], block[X_TRUST_R] = trust_t, trust_r
            self._free = None
        field = None if o.predictor == "none" or reentry else \
            self._prediction(cage_pose) if o.predictor == "increment" else \
            self._rigid_prediction(cage_pose)
        try:
            with self.sim.threads():        # one thread switch per re-solve, not per step
                w, windows, ke = self._equilibrate(cage_pose, field)
        except SimulationError as err:
            self.diagnosis = f"SPH solve failed at cage pose {np.round(cage_pose, 7).tolist()}: {err}"
            block[X_FAILED] = 1.0
            self.wall_s += time.perf_counter() - t_wall
            return
        jump = w - predicted
        if o.free_flight:
            clear = self._clearance(cage_pose)
            if clear > 0.0:
                # the foam let go of the cage in this move (lift-off)
                self._free = (K, float(block[X_TRUST_T]), float(block[X_TRUST_R]))
                self._settled = self._increment = None      # out of contact: nothing to predict
                self._fly(block, cage_pose, clear)
                self._notify(self._record(cage_pose, w, jump, self.sim.steps - steps0, windows,
                                          ke, t_wall))
                return
        if o.predictor == "increment":
            self._remember(cage_pose, reentry)
        if not reentry:
            K = secant_update(K, cage_pose - p_old, -(w - w_old))
        block[X_P0:X_P0 + 6] = cage_pose
        block[X_W0:X_W0 + 6] = w
        block[X_K:X_K + 36] = K.ravel()
        if o.adapt and not reentry:
            self._size_region(block, jump, w)
        block[X_TRUST_F] = max(self._force_fraction * self.load_scale(float(np.linalg.norm(w[:3]))),
                               o.trust_force_floor_n)
        self._peak_n = max(self._peak_n, abs(float(w[2])))
        rec = self._record(cage_pose, w, jump, self.sim.steps - steps0, windows, ke, t_wall)
        if abs(w[2]) > o.jump_floor_n:
            self.max_ke_ratio = max(self.max_ke_ratio, ke)
        while w[2] >= 1000.0 * self._next_kn:
            self._snapshot(f"{self._next_kn} kN", w[2], cage_pose)
            self._next_kn += 1
        self._notify(rec)

    def _notify(self, rec) -> None:
        if self.on_resolve is not None:
            self.on_resolve(self, rec)

    def _record(self, pose, w, jump, steps, windows, ke, t_wall) -> ResolveRecord:
        wall = time.perf_counter() - t_wall
        self.wall_s += wall
        rec = ResolveRecord(pose.copy(), w.copy(), jump, steps, windows, ke, wall,
                            self.sim.steps - self._settle_from if steps else 0,
                            self._predicted if steps else 0.0, self._region_use,
                            self._trust_m)
        self._predicted = 0.0
        self.records.append(rec)
        return rec

    def _clearance(self, pose) -> float:
        """`cage_clearance` (m) of the present particles with the cage at `pose`."""
        b, p = self.body, self.sim.p
        return float(cage_clearance(p.x, p.dx0, b.shape, b.par, np.asarray(pose[:3], float),
                                    rotation_exp(pose[3:])))

    def _place(self, pose) -> None:
        """Put the SPH cage at `pose` at rest, without SPH time (it touches nothing)."""
        self._from, self._to = pose.copy(), pose.copy()
        self._t0 = self._t1 = self.sim.t
        self.body.position = np.array(pose[:3], dtype=float)
        self.body.rotation = rotation_exp(pose[3:])
        self.body.velocity = np.zeros(3)
        self.body.omega = np.zeros(3)

    def _fly(self, block, pose, clear: float) -> None:
        """Proxy block for a cage clear of the foam by `clear` (m): zero wrench and
        tangent, a region no cage point can leave by more than half the gap (the
        rotation radius is the cage's bounding radius)."""
        block[X_P0:X_P0 + 6] = pose
        block[X_W0:X_W0 + 6] = 0.0
        block[X_K:X_K + 36] = 0.0
        block[X_TRUST_T] = 0.5 * clear
        block[X_TRUST_R] = 0.5 * clear / float(self.body.par[7])
        block[X_TRUST_F] = 0.0

    def load_scale(self, force_n: float) -> float:
        """The force (N) the re-solve tolerances are shares of: the larger of `force_n`
        and jump_floor_n and, with scale_from_peak once the load is below
        unload_share of the peak |Fz| answered so far (unloading), that peak."""
        o = self.options
        s = max(force_n, o.jump_floor_n)
        if o.scale_from_peak and force_n < o.unload_share * self._peak_n:
            s = max(s, self._peak_n)
        return s

    def _size_region(self, block, jump, w) -> None:
        o = self.options
        scale_f = self.load_scale(abs(w[2]))
        err = max(np.linalg.norm(jump[:3]) / scale_f,
                  np.linalg.norm(jump[3:]) / (scale_f * LEVER_M)) / o.jump_tolerance
        grow = max(0.25, o.settle_tolerance / o.jump_tolerance) if o.grow_within_settle else 0.25
        f = 0.5 if err > 1.0 else (1.5 if err < grow else 1.0)
        t = min(max(block[X_TRUST_T] * f, o.trust_min_m), o.trust_max_m)
        ratio = t / block[X_TRUST_T]
        block[X_TRUST_T] = t
        block[X_TRUST_R] = block[X_TRUST_R] * ratio
        if o.trust_force_max_fraction > o.trust_force_fraction:
            lo = o.trust_force_fraction * o.trust_min_m / o.trust_m
            self._force_fraction = min(max(self._force_fraction * f, lo),
                                       o.trust_force_max_fraction)

    def _remember(self, pose: np.ndarray, reentry: bool) -> None:
        """Keep the settled particle positions (by pid: the last hold window's mean,
        which the foam's residual vibration averages out of, as the settle test's
        wrench) and the cage pose of this re-solve, and the increment from the last
        one (none across a re-entry)."""
        x = self._x_mean
        if x is None:
            return
        if self._settled is not None and not reentry:
            x0, pose0 = self._settled
            self._increment = (x - x0, pose - pose0)
        else:
            self._increment = None
        self._settled = (x, pose.copy())

    def _prediction(self, target: np.ndarray):
        """The predicted particle displacement (n x 3, m, by pid) for the cage's move
        to `target`: the last increment scaled by the move's projection on the last
        move (lever-scaled), None where the two moves differ in direction
        (PREDICT_MIN_COSINE) or size (PREDICT_MAX_SCALE)."""
        if self._increment is None:
            return None
        du, s_last = self._increment
        if du.shape[0] != self.sim.p.n:
            return None
        d = np.array([1.0, 1.0, 1.0, LEVER_M, LEVER_M, LEVER_M])
        cur = np.concatenate([self.body.position, rotation_log(self.body.rotation)])
        a, b = (target - cur) * d, s_last * d
        nb2 = float(b @ b)
        na = float(np.linalg.norm(a))
        if not (nb2 > 0.0 and na > 0.0):
            return None
        scale = float(a @ b) / nb2
        if float(a @ b) < PREDICT_MIN_COSINE * na * math.sqrt(nb2) or scale > PREDICT_MAX_SCALE:
            return None
        self._predicted = scale
        return scale * du

    def _rigid_prediction(self, target: np.ndarray) -> np.ndarray | None:
        """The cage's rigid displacement from where it is to `target` at each particle
        (n x 3, m, by pid), times a weight: 1 at the cage's bottom face falling
        linearly to 0 at the foam's bottom (the fixed wall), and outside the cage's
        footprint falling linearly to 0 a quarter edge away: the confined column's
        elastic field under a rigid punch, smooth, with no history to carry noise."""
        p = self.sim.p
        cur_p = self.body.position
        R0 = self.body.rotation
        R1 = rotation_exp(target[3:])
        rel = p.x - cur_p
        u = (target[:3] - cur_p) + rel @ (R1 @ R0.T - np.eye(3)).T
        local = rel @ R0                       # particle in the cage frame
        a, b, _ = CAGE_SIZE_M
        out = np.hypot(np.maximum(np.abs(local[:, 0]) - 0.5 * a, 0.0),
                       np.maximum(np.abs(local[:, 1]) - 0.5 * b, 0.0))
        z_bot = -self.options.edge_m
        depth = np.clip((p.x[:, 2] - z_bot) / max(cur_p[2] - z_bot, 1e-9), 0.0, 1.0)
        wgt = depth * np.clip(1.0 - out / (0.25 * self.options.edge_m), 0.0, 1.0)
        field = np.empty_like(u)
        field[p.pid] = u * wgt[:, None]
        self._predicted = 1.0
        return field

    def _inject(self, field_by_pid: np.ndarray, gain: float) -> None:
        """Add `gain` x the field (by pid; m/s after the gain) to the particle
        velocities, the kinetic energy it adds counted as energy put in (the blow-up
        test compares the kinetic energy with that)."""
        sim = self.sim
        p = sim.p
        v0 = p.v.copy()
        p.v += gain * field_by_pid[p.pid]
        dke = 0.5 * float(np.sum(p.mass[:, None] * (p.v ** 2 - v0 ** 2)))
        sim.kinetic_j = max(sim.kinetic_j + dke, 0.0)
        sim.energy_in_j += max(dke, 0.0)

    def _equilibrate(self, target: np.ndarray, field=None) -> tuple[np.ndarray, int, float]:
        """Move the SPH cage to `target` at the quasi-static pace, then hold until the
        window-mean wrench settles; returns (wrench, windows, KE ratio at the end).

        `field` (n x 3, m, by pid): a predicted particle displacement for this move,
        given to the particles as a velocity over the move (sized so that with the
        move's mass-proportional damping they travel the field) and taken out at its
        end, so only what the foam's stresses and contacts did to it remains."""
        o = self.options
        sim = self.sim
        cur = np.concatenate([self.body.position, rotation_log(self.body.rotation)])
        d = target - cur
        length = float(np.linalg.norm(d[:3]) + LEVER_M * np.linalg.norm(d[3:]))
        speed = o.speed_fraction * self.wave_speed
        self._from, self._to = cur, target.copy()
        self._t0 = sim.t
        self._t1 = sim.t + length / speed
        window = o.settle_window_transits * self.transit_s
        # the move's last window (when it lasts one) is the settle test's first: the
        # hold may then end after one window, if the wrench did not change on stopping
        tail_from = self._t1 - window if o.move_window and self._t1 - self._t0 >= window \
            else math.inf
        acc = np.zeros(6)
        n = 0
        duration = self._t1 - self._t0
        if field is not None and duration > 0.0:
            # v0 (1 - exp(-c T)) / c = field: the damped velocity's path over the move
            cT = sim.damping_per_s * duration
            gain = (sim.damping_per_s / -math.expm1(-cT)) if cT > 1e-12 else 1.0 / duration
            self._inject(field, gain)
        else:
            field = None
        while sim.t < self._t1:
            tail = sim.t >= tail_from
            sim.step()
            if tail:
                acc += self.body.wrench_about(self.body.position)
                n += 1
        if field is not None:
            # what is left of the given velocity after the move's damping
            self._inject(field, -gain * math.exp(-sim.damping_per_s * duration))
        self._settle_from = sim.steps
        prev = acc / n if n else None
        w = np.zeros(6)
        ke = 0.0
        sim.damping_per_s = self.hold_damping_per_s
        try:
            for k in range(1, o.settle_max_windows + 1):
                w, ke = self._window_mean(window)
                tol = o.settle_tolerance * self.load_scale(abs(w[2]))
                # out of contact there is no internal energy to compare the kinetic with
                loaded = abs(w[2]) > o.jump_floor_n
                settled = prev is not None and np.all(np.abs(w[:3] - prev[:3]) <= tol) and \
                    np.all(np.abs(w[3:] - prev[3:]) <= tol * LEVER_M) and \
                    (ke <= o.ke_ratio_max or not loaded)
                if settled:
                    return w, k, ke
                prev = w
        finally:
            sim.damping_per_s = self.move_damping_per_s
        return w, o.settle_max_windows, ke

    def _window_mean(self, duration: float) -> tuple[np.ndarray, float]:
        """Mean contact wrench of the particles on the cage about its bottom-face centre
        over `duration` (s) of SPH time, and the KE ratio at its end (with kinetic
        damping: the largest at a kinetic-energy peak in the window)."""
        sim = self.sim
        acc = np.zeros(6)
        track = self.options.predictor == "increment"
        xacc = np.zeros_like(sim.p.x) if track else None
        n = 0
        t_end = sim.t + duration
        rising = False
        ke_prev = sim.kinetic_j
        ratio = 0.0
        while sim.t < t_end:
            sim.step()
            acc += self.body.wrench_about(self.body.position)
            if track:
                xacc[sim.p.pid] += sim.p.x
            n += 1
            ke = sim.kinetic_j
            if self.options.kinetic_damping:
                if ke < ke_prev and rising:
                    # past a kinetic-energy peak: the potential energy is at a minimum
                    # along the current motion, so stop every particle there
                    ratio = max(ratio, sim.ke_ratio())
                    sim.p.v[:] = 0.0
                    sim.kinetic_j = ke = 0.0
                    rising = False
                else:
                    rising = ke > ke_prev
            ke_prev = ke
        if track:
            self._x_mean = xacc / max(n, 1)
        # with kinetic damping the ratio at the window's end is zero by construction:
        # report the largest one seen at a peak instead
        return acc / max(n, 1), max(ratio, sim.ke_ratio())

    # ------------------------------------------------------------ output
    def _snapshot(self, label: str, force_n: float, cage_pose) -> None:
        f = sph_fields(self.sim)
        self.snapshots.append(FieldSnapshot(label, float(force_n), np.asarray(cage_pose).copy(),
                                            {k: f[k] for k in ("position", "density",
                                                               "plastic_strain")}))

    def fields_of(self, block: np.ndarray) -> dict:
        """Scalars for the rig's snapshot documents; the particle fields are kept in
        `snapshots` (written by protocols/sph_run.py)."""
        self._state_calls += 1
        self._snapshot(f"state {self._state_calls}", float(block[X_W0 + 2]),
                       block[X_P0:X_P0 + 6])
        return {"sph_steps": self.sph_steps, "resolves": len(self.records),
                "trust_radius_m": float(block[X_TRUST_T])}

    def run_info(self) -> dict:
        """The run figures the CLI adds to its JSON."""
        return {"particles": self.particles, "sph_steps": self.sph_steps,
                "resolves": len(self.records), "max_ke_ratio": self.max_ke_ratio,
                "sph_wall_s": self.wall_s, "momentum_form": self.sim.num.momentum_form}

    def describe(self) -> dict:
        o = self.options
        d = {"name": self.name, "material_family": self.family, "weak_material": self.weak.name,
             "strong_material": self.strong.name, "particles": self.particles,
             "dx_m": float(self.model.dx), "transit_s": self.transit_s}
        d.update({k: getattr(o, k) for k in o.__dataclass_fields__})
        return d


def build(family: str, fixture: FixtureCoupling, materials=None, winkler_overrides=None,
          resolution: int | None = None, edge_mm: float | None = None,
          momentum_form: str | None = None,
          sph_options: SphOptions | None = None, pair=None, model_factory=None,
          **rest) -> Specimen:
    """Registry builder of "sph": --resolution N, --edge-mm 22.4|25.4, --momentum-form
    mass|volume|consistent; pair and model_factory as SphFoam takes them (the study's foams)."""
    for k, v in (("materials", materials), ("winkler_overrides", winkler_overrides), *rest.items()):
        if v is not None:
            raise SpecimenError(k, v, "not set: the sph specimen takes no such option")
    o = sph_options or SphOptions()
    kw = {}
    if resolution is not None:
        kw["resolution"] = resolution
    if edge_mm is not None:
        kw["edge_m"] = float(edge_mm) * 1e-3
    if momentum_form is not None:
        kw["momentum_form"] = momentum_form
    if kw:
        o = SphOptions(**{**{k: getattr(o, k) for k in o.__dataclass_fields__}, **kw})
    return Specimen(SphFoam(family, o, pair, model_factory), fixture)


register("sph", build)
