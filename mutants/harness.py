"""Mutation harness: apply curated single-line bugs one at a time and run the tests
that should catch each one (`make mutants`; not part of CI).

The mutants are data (mutants/mutants.toml): each names a file, an exact source
snippet that must occur exactly once in it, its replacement, a one-line rationale
and the pytest selectors that should fail. For each mutant the harness

1. copies the files git knows about (tracked, plus untracked ones that are not
   ignored; snapshotted once when the harness starts, so edits made during a long
   run do not leak into it) into a fresh temporary directory, so no __pycache__ and
   no numba cache of the working tree comes along;
2. replaces the snippet in the copy (a snippet found zero times or more than once
   makes the mutant STALE: reported, never counted caught);
3. runs `python -m pytest -x -q <selectors>` in the copy with the copy first on
   PYTHONPATH, NUMBA_CACHE_DIR inside the copy (numba's cache only watches a
   function's own file, and the tick loop inlines kernels from other files: a shared
   cache would run stale code) and a time limit per mutant.

Outcomes: caught (pytest exit 1: a test failed), survived (exit 0), timeout (the
limit was reached; on a loaded machine that may be slowness, not a hang, so it is
not counted caught), error (any other exit, e.g. a collection error: fix the
mutant), stale. Score = caught / (caught + survived + timeout + error); stale
mutants are listed apart and make the exit status nonzero, so a moved snippet
cannot hide.

Before the mutants, the union of their selectors runs once on an unmutated copy
(the baseline): a failing baseline would make every mutant look caught.

Why not mutmut or cosmic-ray: the bugs worth finding here sit in numba kernels.
mutmut 3 instruments functions through a trampoline and skips decorated functions
(every @njit kernel), and both tools generate operator mutants by the thousand with
no rationale; a cold numba compile costs 10-60 s per mutant on the 2-core machine,
so a curated list whose every mutant is a plausible bug is the affordable design.
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_LIST = Path(__file__).with_name("mutants.toml")
DEFAULT_TIMEOUT_S = 600.0
FIELDS = ("id", "layer", "file", "find", "replace", "why", "tests")


@dataclass
class Mutant:
    id: str
    layer: str
    file: str
    find: str
    replace: str
    why: str
    tests: list[str]
    timeout_s: float = DEFAULT_TIMEOUT_S


@dataclass
class Outcome:
    mutant: Mutant
    status: str                # caught | survived | timeout | error | stale
    wall_s: float = 0.0
    detail: str = ""
    output: str = field(default="", repr=False)


def load_mutants(path: Path) -> list[Mutant]:
    """The [[mutant]] tables of a TOML file, validated (names the entry and key)."""
    data = tomllib.loads(path.read_text())
    out, seen = [], set()
    for i, t in enumerate(data.get("mutant", [])):
        where = f"{path.name}: mutant[{i}] ({t.get('id', '?')})"
        missing = [k for k in FIELDS if k not in t]
        extra = sorted(set(t) - set(FIELDS) - {"timeout_s"})
        if missing or extra:
            raise SystemExit(f"{where}: missing {missing} / unknown {extra}")
        if t["id"] in seen:
            raise SystemExit(f"{where}: duplicate id")
        if t["find"] == t["replace"] or not t["tests"]:
            raise SystemExit(f"{where}: replace equals find, or no tests")
        seen.add(t["id"])
        out.append(Mutant(**t))
    return out


def stale_reason(m: Mutant, root: Path) -> str:
    """'' when the snippet occurs exactly once in the file, else why not."""
    p = root / m.file
    if not p.is_file():
        return f"{m.file} not found"
    n = p.read_text().count(m.find)
    return "" if n == 1 else f"snippet found {n} times in {m.file}"


def tree_files(root: Path) -> list[str]:
    res = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         cwd=root, capture_output=True, check=True)
    return [f for f in res.stdout.decode().split("\0") if f]


def copy_tree(root: Path, files: list[str], dest: Path) -> None:
    for f in files:
        src = root / f
        if src.is_file():                  # a tracked file deleted in the work tree is skipped
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f)


def run_tests(copy: Path, tests: list[str], timeout_s: float) -> tuple[int | None, str, float]:
    """(pytest exit status or None on timeout, output tail, wall s) in the copy."""
    env = dict(os.environ)
    env.update(PYTHONPATH=str(copy), NUMBA_CACHE_DIR=str(copy / ".numba_cache"),
               PYTHONDONTWRITEBYTECODE="1", NUMBA_NUM_THREADS=env.get("NUMBA_NUM_THREADS", "1"),
               MPLBACKEND="Agg")
    # the copy, not an editable install of the work tree, must provide the packages
    probe = ("import controllers, protocols, rig, solver, sys; "
             "sys.exit(any(not m.__file__.startswith(sys.argv[1]) "
             "for m in (controllers, protocols, rig, solver)))")
    if subprocess.run([sys.executable, "-c", probe, str(copy)], cwd=copy, env=env).returncode:
        return 3, "packages were imported from outside the mutated copy", 0.0
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, cwd=copy, env=env, capture_output=True, text=True,
                           timeout=timeout_s)
        code, out = p.returncode, p.stdout + p.stderr
    except subprocess.TimeoutExpired as exc:
        code, out = None, (exc.stdout or b"").decode(errors="replace") if isinstance(
            exc.stdout, bytes) else (exc.stdout or "")
    return code, out[-4000:], time.perf_counter() - t0


def failing_test(output: str) -> str:
    for line in output.splitlines():
        if line.startswith(("FAILED ", "ERROR ")):
            return line.split(" - ")[0]
    return ""


def snapshot(root: Path) -> tuple[Path, list[str]]:
    """A private copy of the tree as it is now, and its file list."""
    files = tree_files(root)
    snap = Path(tempfile.mkdtemp(prefix="vivo-mutant-snapshot-"))
    copy_tree(root, files, snap)
    return snap, files


def run_mutant(m: Mutant, root: Path, files: list[str], keep: bool) -> Outcome:
    reason = stale_reason(m, root)
    if reason:
        return Outcome(m, "stale", detail=reason)
    tmp = Path(tempfile.mkdtemp(prefix=f"vivo-mutant-{m.id}-"))
    try:
        copy_tree(root, files, tmp)
        target = tmp / m.file
        target.write_text(target.read_text().replace(m.find, m.replace, 1))
        code, out, wall = run_tests(tmp, m.tests, m.timeout_s)
    finally:
        if not keep:
            shutil.rmtree(tmp, ignore_errors=True)
    if code is None:
        return Outcome(m, "timeout", wall, f"no result in {m.timeout_s:g} s", out)
    if code == 1:
        return Outcome(m, "caught", wall, failing_test(out), out)
    if code == 0:
        return Outcome(m, "survived", wall, "", out)
    return Outcome(m, "error", wall, f"pytest exit {code}", out)


def baseline(mutants: list[Mutant], root: Path, files: list[str]) -> None:
    every = {t for m in mutants for t in m.tests}
    # a test named on its own and through its whole file would run twice
    tests = sorted(t for t in every if t.split("::")[0] == t or t.split("::")[0] not in every)
    tmp = Path(tempfile.mkdtemp(prefix="vivo-mutant-baseline-"))
    try:
        copy_tree(root, files, tmp)
        code, out, wall = run_tests(tmp, tests, DEFAULT_TIMEOUT_S * 2)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"baseline: {len(tests)} selectors on the unmutated tree, pytest exit {code} "
          f"({wall:.0f} s)", flush=True)
    if code != 0:
        print(out, file=sys.stderr)
        raise SystemExit("baseline failed: the named tests must pass before mutating")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mutants", type=Path, default=DEFAULT_LIST, help="TOML list of mutants")
    ap.add_argument("-j", "--jobs", type=int, default=1,
                    help="mutants run at once (default 1: the machine is shared)")
    ap.add_argument("--only", action="append", default=[], metavar="ID",
                    help="run only this mutant (repeatable)")
    ap.add_argument("--list", action="store_true",
                    help="list the mutants and whether each snippet still matches, run nothing")
    ap.add_argument("--skip-baseline", action="store_true",
                    help="do not run the named tests on the unmutated tree first")
    ap.add_argument("--keep", action="store_true", help="keep the temporary copies")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE",
                    help="also write the outcomes as JSON")
    ap.add_argument("--min-score", type=float, default=90.0,
                    help="exit 1 below this score in percent (default 90)")
    a = ap.parse_args(argv)
    if a.jobs < 1:
        ap.error(f"-j/--jobs {a.jobs}: must be >= 1")
    mutants = load_mutants(a.mutants)
    if a.only:
        unknown = sorted(set(a.only) - {m.id for m in mutants})
        if unknown:
            ap.error(f"--only {unknown[0]}: no such mutant (see --list)")
        mutants = [m for m in mutants if m.id in a.only]
    if a.list:
        for m in mutants:
            reason = stale_reason(m, ROOT)
            print(f"{m.id:38s} {m.layer:22s} {m.file:38s} {'STALE: ' + reason if reason else 'ok'}")
            print(f"{'':38s} {m.why}")
        return 0
    t0 = time.perf_counter()
    snap, files = snapshot(ROOT)
    outcomes: list[Outcome] = []
    try:
        live = [m for m in mutants if not stale_reason(m, snap)]
        if not a.skip_baseline and live:
            baseline(live, snap, files)
        with cf.ThreadPoolExecutor(max_workers=a.jobs) as pool:
            futs = [pool.submit(run_mutant, m, snap, files, a.keep) for m in mutants]
            for fut in cf.as_completed(futs):
                o = fut.result()
                outcomes.append(o)
                print(f"{o.status.upper():9s} {o.mutant.id:38s} {o.wall_s:6.0f} s  {o.detail}",
                      flush=True)
    finally:
        shutil.rmtree(snap, ignore_errors=True)
    order = {m.id: i for i, m in enumerate(mutants)}
    outcomes.sort(key=lambda o: order[o.mutant.id])
    counts = {s: sum(o.status == s for o in outcomes)
              for s in ("caught", "timeout", "survived", "error", "stale")}
    scored = counts["caught"] + counts["timeout"] + counts["survived"] + counts["error"]
    score = 100.0 * counts["caught"] / scored if scored else 0.0
    wall = time.perf_counter() - t0
    print(f"\n{'mutant':38s} {'layer':22s} outcome")
    for o in outcomes:
        print(f"{o.mutant.id:38s} {o.mutant.layer:22s} {o.status}"
              + (f"  ({o.detail})" if o.status in ("stale", "error") else ""))
    print(f"\nscore {score:.1f} % ({counts['caught']} of {scored} caught; "
          f"{counts['survived']} survived, {counts['error']} error, {counts['timeout']} timeout, "
          f"{counts['stale']} STALE) in {wall:.0f} s with -j {a.jobs}")
    for o in outcomes:
        if o.status in ("survived", "error", "timeout"):
            print(f"\n--- {o.status}: {o.mutant.id} ({o.mutant.file}): {o.mutant.why}\n"
                  f"{o.output[-1500:]}", file=sys.stderr)
    if counts["stale"]:
        print("STALE mutants: their snippet moved; re-point `find` in "
              f"{a.mutants.name} (see --list)", file=sys.stderr)
    if a.json:
        a.json.write_text(json.dumps({
            "score_pct": score, "wall_s": wall, "jobs": a.jobs, "counts": counts,
            "mutants": [{"id": o.mutant.id, "layer": o.mutant.layer, "file": o.mutant.file,
                         "status": o.status, "wall_s": o.wall_s, "detail": o.detail}
                        for o in outcomes]}, indent=1))
    return 0 if score >= a.min_score and not counts["stale"] and not counts["error"] else 1


if __name__ == "__main__":
    sys.exit(main())
