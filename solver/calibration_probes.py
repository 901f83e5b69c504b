"""SPH probe runs that calibrate the macro-element (solver/macro_element.py).

Each probe is one `solver.sph.drivers.cage_force_ramp` run of the rigid cage on a
22.4 mm foam cube (as tested), quasi-static, to `PEAK_N`:

- `u_weak_locked`, `u_strong_locked`: a uniform cube of the family's 20 PCF (30 PCF)
  foam, the cage's rotations and x-y held, with an unload-reload loop half-way:
  each half's backbone (vertical force vs subsidence) and its elastic unloading slope;
- `sandwich_locked`: the sandwich, rotations and x-y held: subsidence and the
  moment that keeps the cage level;
- `sandwich_free`: the sandwich, nothing held (the FC rig's condition): subsidence,
  tilt and lateral drift;
- `sandwich_xy_held`: the sandwich, x-y held, rotations free (the study's FE set-up):
  held out of the fit, the check on a run the fit did not see.

A probe's result is data (`ProbeResult`) cached as JSON in solver/calibration_data/
so the fit re-runs without SPH and a test can check the shipped fit against it.
Units: SI (m, rad, N, N m) in the arrays; the JSON keeps SI and says so.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

#: Cube edge (m): the 22.4 mm blocks as tested.
EDGE_M = 22.4e-3
#: Peak vertical force of every probe (N): the FC/BSJ SOP's 4 kN.
PEAK_N = 4000.0
#: Load path of the backbone probes (time, force fractions): loading to half the
#: peak, unloading to a tenth, reloading to the peak.
LOOP_PATH = ((0.0, 0.0), (0.5, 0.5), (0.7, 0.05), (1.6, 1.0))
RAMP_PATH = ((0.0, 0.0), (1.0, 1.0))
XY = (True, True, False, False, False, False)
ROT_LOCKED = (True, True, False, True, True, True)
FREE = (False,) * 6


@dataclass(frozen=True)
class ProbeSpec:
    name: str
    uniform: str | None
    locked: tuple
    load_path: tuple
    fitted: bool
    what: str


PROBES = (
    ProbeSpec("u_weak_locked", "weak", ROT_LOCKED, LOOP_PATH, True,
              "uniform 20 PCF, rotation-locked, unload-reload: weak backbone, elastic slope"),
    ProbeSpec("u_strong_locked", "strong", ROT_LOCKED, LOOP_PATH, True,
              "uniform 30 PCF, rotation-locked, unload-reload: strong backbone, elastic slope"),
    ProbeSpec("sandwich_locked", None, ROT_LOCKED, RAMP_PATH, True,
              "sandwich, rotation-locked: subsidence, moment holding the cage level"),
    ProbeSpec("sandwich_free", None, FREE, RAMP_PATH, True,
              "sandwich, all free (FC-like): subsidence, tilt, drift"),
    ProbeSpec("sandwich_xy_held", None, XY, RAMP_PATH, False,
              "sandwich, x-y held, rotations free (study FE set-up): held out"),
)
PROBE_NAMES = tuple(p.name for p in PROBES)
DATA_DIR = Path(__file__).with_name("calibration_data")


class ProbeFailed(RuntimeError):
    """An SPH probe run that failed; names the probe."""

    def __init__(self, probe: str, reason: str):
        super().__init__(f"SPH probe '{probe}' failed: {reason}")
        self.probe = probe


@dataclass
class ProbeResult:
    """One probe's sampled history (SI, world frame, about the cage's bottom-face
    centre): time_s, force_n (compressive +), pose (x, y, z m, rx, ry, rz rad),
    wrench (Fx, Fy, Fz N, Mx, My, Mz N m, contact on the cage)."""

    name: str
    material: str
    resolution: int
    edge_m: float
    peak_n: float
    time_s: list
    force_n: list
    pose: list
    wrench: list
    particles: int
    wall_s: float
    max_ke_ratio: float
    date: str

    @property
    def subsidence_m(self) -> np.ndarray:
        return -np.asarray(self.pose)[:, 2]

    def to_json(self) -> dict:
        d = asdict(self)
        d["units"] = "SI: s, m, rad, N, N m"
        return d

    @classmethod
    def from_json(cls, d: dict) -> "ProbeResult":
        d = {k: v for k, v in d.items() if k != "units"}
        return cls(**d)


def probe_path(material: str, resolution: int, name: str, directory: Path | None = None) -> Path:
    return Path(directory or DATA_DIR) / f"{material}_r{resolution}_{name}.json"


def run_probe(spec: ProbeSpec, material: str, resolution: int, samples: int = 160,
              on_sample=None) -> ProbeResult:
    """Run one probe with the SPH solver; a SimulationError or a non-finite history
    becomes ProbeFailed naming the probe."""
    from solver.sph import SimulationError, drivers
    try:
        r = drivers.cage_force_ramp(PEAK_N, material, resolution, edge=EDGE_M,
                                    locked=spec.locked, uniform=spec.uniform,
                                    load_path=spec.load_path, samples=samples,
                                    on_sample=on_sample)
    except SimulationError as err:
        raise ProbeFailed(spec.name, str(err)) from err
    h = r.history.arrays()
    if not (np.all(np.isfinite(h["pose"])) and np.all(np.isfinite(h["wrench"]))):
        raise ProbeFailed(spec.name, "non-finite cage pose or wrench in the history")
    return ProbeResult(spec.name, material, int(resolution), EDGE_M, PEAK_N,
                       h["time_s"].tolist(), h["force_n"].tolist(), h["pose"].tolist(),
                       h["wrench"].tolist(), int(r.sim.p.n), float(r.wall_s),
                       float(r.max_ke_ratio), time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))


def save(result: ProbeResult, directory: Path | None = None) -> Path:
    """Write a probe's JSON atomically (a temporary file renamed), so a crash never
    leaves a half-written cache entry."""
    path = probe_path(result.material, result.resolution, result.name, directory)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result.to_json()))
    tmp.replace(path)
    return path


#: History arrays of a cached probe and the width of one row (1 for a scalar series).
_SERIES = {"time_s": 1, "force_n": 1, "pose": 6, "wrench": 6}


def load(material: str, resolution: int, name: str, directory: Path | None = None) -> ProbeResult | None:
    """The cached probe `name` of `material` at `resolution` per edge, or None if there
    is none. A cache file that cannot be that probe's result (not JSON, fields
    missing, another material, resolution or probe, a non-finite or ragged history)
    is a SpecimenError naming the file, the field, the value and what is allowed."""
    from solver.errors import SpecimenError
    path = probe_path(material, resolution, name, directory)
    if not path.exists():
        return None
    where = f"cached SPH probe {path}"
    try:
        d = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise SpecimenError("file", path.name,
                            f"a probe result written by this command ({err})", where) from None
    if not isinstance(d, dict):
        raise SpecimenError("file", type(d).__name__, "a JSON object (a probe result)", where)
    fields = [f for f in ProbeResult.__dataclass_fields__]
    missing = [f for f in fields if f not in d]
    if missing:
        raise SpecimenError(missing[0], "missing", "present (a probe result written by this "
                            "command; delete the file or pass --rerun)", where)
    for field, want in (("material", material), ("resolution", resolution), ("name", name)):
        if d[field] != want:
            raise SpecimenError(field, d[field], f"{want!r} (the file's name says so)", where)
    n = None
    for key, width in _SERIES.items():
        a = np.asarray(d[key], dtype=float) if isinstance(d[key], list) else None
        shape_ok = a is not None and a.ndim == (1 if width == 1 else 2) and (
            width == 1 or a.shape[1] == width)
        if not shape_ok or (n is not None and len(a) != n) or len(a) < 2:
            rows = "numbers" if width == 1 else f"{width}-rows"
            raise SpecimenError(key, "ragged or empty" if a is not None else d[key],
                                f"a list of at least 2 {rows} as long as time_s", where)
        if not np.all(np.isfinite(a)):
            raise SpecimenError(key, "non-finite entries", "finite numbers (a probe whose "
                                "SPH run failed is never cached: rerun it)", where)
        n = len(a)
    return ProbeResult.from_json(d)


def spec(name: str) -> ProbeSpec:
    return next(p for p in PROBES if p.name == name)


def main(argv=None) -> int:
    """python -m solver.calibration_probes MATERIAL RESOLUTION [NAMES...]: run and
    cache probes (for background runs; `vivo-bench calibrate --from-sph` is the
    user's command)."""
    import sys
    args = list(sys.argv[1:] if argv is None else argv)
    material, resolution = args[0], int(args[1])
    names = args[2:] or list(PROBE_NAMES)
    for n in names:
        t0 = time.perf_counter()
        res = run_probe(spec(n), material, resolution)
        p = save(res)
        print(f"{n}: {res.particles} particles, {time.perf_counter() - t0:.0f} s, "
              f"subsidence {res.subsidence_m[-1] * 1e3:.3f} mm, tilt "
              f"{math.degrees(float(np.linalg.norm(np.asarray(res.pose)[-1, 3:5]))):.2f} deg "
              f"-> {p}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
