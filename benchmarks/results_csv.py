"""The benchmarks' result tables: one CSV per run of a script, its first line a comment
saying which command made it and what the units are, then a header row and the rows
(the keys of the first row name the columns); and the figures beside them."""
from __future__ import annotations

import csv
import json
from pathlib import Path


def write_rows(path: Path, made_by: str, rows: list[dict]) -> Path:
    """Write `rows` to `path` under a `# made by: <made_by>` line; returns the path."""
    with Path(path).open("w", newline="") as fh:
        fh.write(f"# made by: {made_by}\n")
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return Path(path)


def print_json(obj: dict, path: Path | None = None) -> str:
    """Print `obj` as indented JSON and, with `path`, write it there too; returns the text."""
    text = json.dumps(obj, indent=1)
    if path is not None:
        Path(path).write_text(text)
    print(text)
    return text


def save_figure(fig, axes, path: Path) -> Path:
    """Grid and legend on every panel of `axes` (a 2-D array), then the figure laid out,
    written to `path` at 120 dpi and closed; returns the path."""
    import matplotlib.pyplot as plt
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
