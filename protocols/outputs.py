"""One rule for every output path a command writes (`--out`, `--plot`, `--csv`, ...).

Checked before any work starts, so a run never fails half-way on its output:

- an existing file is refused unless `--overwrite` is given;
- an existing folder where a file is wanted is refused (even with `--overwrite`);
- a missing parent folder is created, and the command says so on stderr
  (never silently);
- a folder output (e.g. `compare --out DIR`) may exist; the files that will be
  written inside it are each checked by the same rule;
- a resumable output (`sweep --out` with `--resume`) must exist, to be continued.

Errors are `OutputError` (a ValueError: the CLI prints one line, exit status 2)
naming the flag, the path and what is allowed.
"""
from __future__ import annotations

import sys
from pathlib import Path

from rig.errors import RigError


class OutputError(RigError):
    """An output path refused before any work (flag, path, allowed)."""


def check_file(flag: str, path, overwrite: bool = False, *, suffixes=None,
               resume: bool | None = None) -> Path:
    """Validate an output file path for `flag`; returns it as a Path (not created).

    `resume` is for an output a command can continue (a sweep's table): True means
    it is to be continued, so it must exist already (the one exception to the rule:
    no --overwrite needed, and --overwrite is refused); False (resumable, starting
    afresh) names --resume as the other way past an existing file; None (default) is
    an ordinary output."""
    p = Path(path)
    if p.is_dir():
        raise OutputError(flag, str(p), "a file path (this is a folder)")
    if suffixes and p.suffix.lower() not in suffixes:
        raise OutputError(flag, str(p), "a file name ending in " + " | ".join(suffixes))
    if resume:
        if overwrite:
            raise OutputError("--overwrite", True, "not with --resume (which continues the file)")
        if not p.is_file():
            raise OutputError("--resume", str(p), f"an existing {flag} file to continue")
        return p
    if p.exists() and not overwrite:
        more = ", or --resume to continue it" if resume is False else ""
        raise OutputError(flag, str(p), f"a path that does not exist yet (or add --overwrite{more})")
    if p.parent.exists() and not p.parent.is_dir():
        raise OutputError(flag, str(p), f"a path whose parent {p.parent} is a folder")
    return p


def check_folder(flag: str, path, names=(), overwrite: bool = False) -> Path:
    """Validate an output folder for `flag` and the `names` that will be written in it."""
    d = Path(path)
    if d.exists() and not d.is_dir():
        raise OutputError(flag, str(d), "a folder (this is a file)")
    for name in names:
        check_file(flag, d / name, overwrite)
    return d


def prepare(path, stream=None) -> Path:
    """Create the missing parent folders of an output file (after the checks), saying so."""
    p = Path(path)
    if not p.parent.exists():
        p.parent.mkdir(parents=True)
        print(f"vivo-bench: created folder {p.parent}", file=stream or sys.stderr)
    return p


def prepare_folder(path, stream=None) -> Path:
    """Create an output folder if missing, saying so."""
    d = Path(path)
    if not d.exists():
        d.mkdir(parents=True)
        print(f"vivo-bench: created folder {d}", file=stream or sys.stderr)
    return d

