"""What neighbour rebuilds cost, and whether the physics moved (issue 14's speed point).

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/bench_sph_rebuild.py \
        [--case indent|cage|bench|cost] [--resolution N] [--depth-mm 3] [--steps 400] [--tag NAME]

- `indent` (default): `vivo-bench indent flat` (solver.sph.drivers.indent, all-bone
  SB-CF-187, the default pacing) at `--resolution` particles per 10 mm (16), stopped
  at the first sample past `--depth-mm`;
- `cage`: the free cage ramp to 1500 N at 6 per edge, as tests/test_sph_cage.py runs it;
- `bench`: solver/sph/benchmark.py's punch into a foam cube (16 per edge), `--steps`;
- `cost`: a warm full rebuild against refreshes of 8 / 100 / 400 movers on the
  indentation prism (16 per 10 mm): the figures behind neighbours.MAX_MOVER_SHARE.

The solver's rebuild and its decision are instrumented from outside (wrappers, no
solver change), for this tree's code and for the code before the movers' refresh:

- SPH steps, full list rebuilds, rebuilds per 1000 steps, movers' refreshes;
- wall time of the steps, of the rebuilds (`Simulation._rebuild`: sort, list, ghosts)
  and of the decisions (`NeighbourList.needs_rebuild`, the movers' check and, in this
  tree, the refreshes it makes);
- how each decision past the skin bound ended (refreshed / kept, or rebuilt: mover
  near a wall, missing pair, too many movers, past MAX_DEFER_SKINS) and the movers;
- the results (punch force; the cage's subsidence and tilt) and a fingerprint of the
  final state (positions, velocities, stresses by particle id), so two trees' physics
  can be compared bit for bit.

Writes benchmarks/results/bench_sph_rebuild_<case...>[_<tag>].json, with `uptime`'s
load before and after (the host is shared: compare trees A/B only, side by side).
"""
from __future__ import annotations

import argparse
import copy
import hashlib
import json
import math
import subprocess
import time
from collections import Counter
from pathlib import Path

import numba
import numpy as np

from solver.sph import integrator, neighbours
from solver.sph.benchmark import indenter_case
from solver.sph.drivers import cage_force_ramp, indent
from solver.sph.geometry import indentation_prism

OUT = Path(__file__).parent / "results"
#: The movers' check's answers: before the refresh (neighbours._mover_check) and now
#: (NeighbourList.last_answer).
CHECK_ANSWER = {0: "kept", 1: "mover near a wall", 2: "missing pair", 3: "too many movers"}
NEW_ANSWER = {0: "refreshed", 1: "mover near a wall", 3: "too many movers",
              4: "past MAX_DEFER_SKINS"}


class _Reached(Exception):
    """The run passed the requested depth."""


def _load() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def fingerprint(sim) -> str:
    """sha256 of positions, velocities and stresses ordered by particle id."""
    k = np.argsort(sim.p.pid, kind="stable")
    h = hashlib.sha256()
    for a in (sim.p.x, sim.p.v, sim.p.sig):
        h.update(np.ascontiguousarray(a[k]).tobytes())
    return h.hexdigest()


class Instrument:
    """Wrappers around the solver's rebuild and its decision (no solver change), for
    this tree's code and for the code before the movers' refresh (`_mover_check`)."""

    def __init__(self):
        self.rebuild_s = self.decide_s = self.refresh_s = 0.0
        self.answers = Counter()
        self.movers = []            # movers per refresh (or per failed check, before)
        self.rebuild_steps = []
        self.rebuild_each_s = []    # each rebuild's wall time (the first loads the kernels)
        self.refresh_each_s = []
        self.refreshes = 0
        self.refreshed_rows = 0
        self._saved = []

    def _patch(self, owner, name, fn):
        self._saved.append((owner, name, getattr(owner, name)))
        setattr(owner, name, fn)

    def __enter__(self):
        st = self
        orig_rebuild = integrator.Simulation._rebuild
        orig_needs = neighbours.NeighbourList.needs_rebuild
        box = {}

        def rebuild(sim):
            t0 = time.perf_counter()
            orig_rebuild(sim)
            st.rebuild_each_s.append(time.perf_counter() - t0)
            st.rebuild_s += st.rebuild_each_s[-1]
            st.rebuild_steps.append(sim.steps)

        def needs(nl, *a, **k):
            box["answer"] = None
            t0 = time.perf_counter()
            out = orig_needs(nl, *a, **k)
            st.decide_s += time.perf_counter() - t0
            answer = box["answer"]
            if getattr(nl, "last_answer", None) is not None:
                answer = NEW_ANSWER[nl.last_answer]
            if answer is not None:
                st.answers[answer] += 1
            elif out:
                st.answers["skin used up or MAX_DEFER_SKINS"] += 1
            return out

        self._patch(integrator.Simulation, "_rebuild", rebuild)
        self._patch(neighbours.NeighbourList, "needs_rebuild", needs)
        if hasattr(neighbours, "_mover_check"):          # the code before the refresh
            orig_check = neighbours._mover_check

            def check(x, x_ref, h, cells, cstart, dims, size, cutoff2, free2, *rest):
                rc = orig_check(x, x_ref, h, cells, cstart, dims, size, cutoff2, free2, *rest)
                box["answer"] = CHECK_ANSWER[int(rc)]
                if int(rc) != 0:
                    st.movers.append(int((((x - x_ref) ** 2).sum(axis=1) > free2).sum()))
                return rc

            self._patch(neighbours, "_mover_check", check)
        if hasattr(neighbours.NeighbourList, "_refresh"):
            orig_refresh = neighbours.NeighbourList._refresh

            def refresh(nl, x, movers):
                t0 = time.perf_counter()
                orig_refresh(nl, x, movers)
                st.refresh_each_s.append(time.perf_counter() - t0)
                st.refresh_s += st.refresh_each_s[-1]
                st.refreshes += 1
                st.refreshed_rows += int(movers.size)
                st.movers.append(int(movers.size))

            self._patch(neighbours.NeighbourList, "_refresh", refresh)
        return self

    def __exit__(self, *exc):
        for owner, name, fn in reversed(self._saved):
            setattr(owner, name, fn)
        return False

    def summary(self, sim, wall: float) -> dict:
        movers = np.asarray(self.movers or [0])
        gaps = np.diff(self.rebuild_steps) if len(self.rebuild_steps) > 1 else np.zeros(1)
        return {
            "particles": sim.p.n, "steps": sim.steps, "rebuilds": sim.rebuilds,
            "rebuilds_per_1000_steps": 1000.0 * sim.rebuilds / max(1, sim.steps),
            "steps_between_rebuilds_median": float(np.median(gaps)),
            "refreshes": self.refreshes, "refreshed_rows": self.refreshed_rows,
            "wall_s": wall, "rebuild_s": self.rebuild_s, "decide_s": self.decide_s,
            "refresh_s": self.refresh_s,
            "rebuild_share_of_wall": self.rebuild_s / wall,
            "decide_share_of_wall": self.decide_s / wall,
            "ms_per_rebuild": 1e3 * self.rebuild_s / max(1, sim.rebuilds),
            # medians leave out the first call's kernel loading (or compiling)
            "ms_per_rebuild_median_after_first": 1e3 * _median(self.rebuild_each_s[1:]),
            "ms_per_refresh_median_after_first": 1e3 * _median(self.refresh_each_s[1:]),
            "ms_per_step": 1e3 * wall / max(1, sim.steps),
            "ms_per_step_without_rebuilds_and_decisions":
                1e3 * (wall - self.rebuild_s - self.decide_s) / max(1, sim.steps),
            "particle_steps_per_s": sim.p.n * sim.steps / wall,
            "decisions_past_skin": dict(self.answers),
            "movers": {"median": float(np.median(movers)), "max": int(movers.max()),
                       "count": int(movers.size)},
            "mean_neighbours": sim.nl.mean_neighbours,
            "state_sha256": fingerprint(sim),
            "rebuild_at_step": self.rebuild_steps,
        }


def _median(values) -> float:
    return float(np.median(values)) if len(values) else 0.0


def run_indent(resolution: int, depth_mm: float) -> dict:
    """The flat indentation to the first sample past depth_mm."""
    sims = []

    def on_sample(sim, hist):
        if not sims:
            sims.append((sim, hist))
        if hist.depth_m[-1] >= depth_mm * 1e-3:
            raise _Reached

    with Instrument() as ins:
        t0 = time.perf_counter()
        try:
            indent("flat", resolution=resolution, on_sample=on_sample, snapshot_depths=[])
        except _Reached:
            pass
        wall = time.perf_counter() - t0
    sim, hist = sims[0]
    force = np.asarray(hist.force_n, dtype=float)
    return {"case": "indent flat", "resolution": resolution, "depth_mm": depth_mm,
            **ins.summary(sim, wall), "samples": int(force.size),
            "depth_reached_mm": 1e3 * float(hist.depth_m[-1]),
            "punch_force_last_n": float(force[-1]), "punch_force_max_n": float(force.max()),
            "force_history_sha256": hashlib.sha256(force.tobytes()).hexdigest()}


def run_cage(resolution: int) -> dict:
    """The free cage ramp to 1500 N as tests/test_sph_cage.py runs it."""
    with Instrument() as ins:
        r = cage_force_ramp(max_force=1500.0, family="CF-Issa", resolution=resolution,
                            edge=22.4e-3, samples=10, locked=(False,) * 6)
    body = r.sim.bodies[0]
    rot = body.rotation
    return {"case": "cage ramp, free, 1500 N", "resolution": resolution,
            **ins.summary(r.sim, r.wall_s),
            "subsidence_mm": -1e3 * float(body.position[2]),
            "tilt_about_y_deg": math.degrees(math.atan2(rot[0, 2], rot[2, 2]))}


def run_bench(resolution: int, steps: int) -> dict:
    """solver/sph/benchmark.py's case (the punch into a foam cube), `steps` steps."""
    sim = indenter_case(resolution)
    with Instrument() as ins:
        t0 = time.perf_counter()
        sim.run(steps)
        wall = time.perf_counter() - t0
    return {"case": "benchmark block", "resolution": resolution, **ins.summary(sim, wall),
            "punch_force_n": float(np.linalg.norm(sim.bodies[0].contact[:3]))}


def run_cost(resolution: int, repeats: int = 5) -> dict:
    """A full rebuild against refreshes of 8, 100 and 400 movers (each moved 0.15 dx in
    a random direction) on the indentation prism at `resolution` per 10 mm, warm, in
    one process: the figures behind neighbours.MAX_MOVER_SHARE."""
    m = indentation_prism(resolution, "SB-CF-187", 0.0, 0, friction=0.15)
    sim = integrator.Simulation(m.particles, m.table, walls=m.walls, domain=m.domain)
    rebuild = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim._rebuild()
        rebuild.append(time.perf_counter() - t0)
    rng = np.random.default_rng(0)
    dx = float(sim.p.dx0.min())
    refresh = {}
    for k in (8, 100, 400):
        ts = []
        for _ in range(repeats):
            nl = copy.deepcopy(sim.nl)
            x = nl.x_ref.copy()
            movers = np.sort(rng.choice(x.shape[0], k, replace=False))
            d = rng.normal(size=(k, 3))
            x[movers] += 0.15 * dx * d / np.linalg.norm(d, axis=1)[:, None]
            t0 = time.perf_counter()
            nl._refresh(x, movers)
            ts.append(time.perf_counter() - t0)
        refresh[str(k)] = ts
    return {"case": "rebuild against refresh", "resolution": resolution, "particles": sim.p.n,
            "rebuild_ms_median": 1e3 * _median(rebuild[1:]), "rebuild_s_all": rebuild,
            "refresh_ms_median": {k: 1e3 * _median(v[1:]) for k, v in refresh.items()},
            "refresh_s_all": refresh}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", choices=("indent", "cage", "bench", "cost"), default="indent")
    ap.add_argument("--resolution", type=int, default=None,
                    help="per 10 mm (indent, default 16), per edge (cage 6, bench 16)")
    ap.add_argument("--depth-mm", type=float, default=3.0, help="indent only")
    ap.add_argument("--steps", type=int, default=400, help="bench only")
    ap.add_argument("--tag", default="")
    args = ap.parse_args()
    res = args.resolution or {"indent": 16, "cage": 6, "bench": 16, "cost": 16}[args.case]
    if res < 2:
        ap.error(f"--resolution {res}: must be >= 2")
    if args.case == "indent" and not 0.0 < args.depth_mm <= 10.0:
        ap.error(f"--depth-mm {args.depth_mm}: must be in (0, 10] mm")
    if args.case == "bench" and args.steps < 1:
        ap.error(f"--steps {args.steps}: must be >= 1")
    before = _load()
    cpu0 = time.process_time()
    if args.case == "indent":
        out = run_indent(res, args.depth_mm)
        name = f"bench_sph_rebuild_{res}_{args.depth_mm:g}mm"
    elif args.case == "cage":
        out = run_cage(res)
        name = f"bench_sph_rebuild_cage_{res}"
    elif args.case == "bench":
        out = run_bench(res, args.steps)
        name = f"bench_sph_rebuild_bench_{res}_{args.steps}"
    else:
        out = run_cost(res)
        name = f"bench_sph_rebuild_cost_{res}"
    out.update(cpu_s=time.process_time() - cpu0, load_before=before, load_after=_load(),
               numba_threads=numba.get_num_threads(), code=_code())
    path = OUT / (name + (f"_{args.tag}" if args.tag else "") + ".json")
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: v for k, v in out.items() if k != "rebuild_at_step"}, indent=1))


def _code() -> str:
    """The tree's commit (and + when it has uncommitted changes)."""
    root = Path(__file__).resolve().parent.parent
    git = ["git", "-C", str(root)]
    head = subprocess.run(git + ["rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    dirty = subprocess.run(git + ["status", "--porcelain", "solver"], capture_output=True,
                           text=True).stdout.strip()
    return head + ("+" if dirty else "") if head else "unknown (not a git tree)"


if __name__ == "__main__":
    main()
