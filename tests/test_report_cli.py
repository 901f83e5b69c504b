"""`vivo-bench compare --out DIR` (figures, table, report, both files), `plot` and `score`,
run as a user runs them."""
import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from protocols.report import FIGURES, REPORT_FILES
from protocols.run_plots import curves_from_file, plot_subsidence


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "protocols.cli", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


def main(capsys, *args):
    """The CLI in-process (as tests/test_protocols_cli.py): (exit status, stdout, stderr)."""
    from protocols.cli import main as cli_main
    rc = cli_main(list(args))
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    d = tmp_path_factory.mktemp("compare") / "out"
    p = cli("compare", "--speedup", "100", "--out", str(d))
    assert p.returncode == 0, p.stderr
    return d, p


def test_compare_writes_the_figures_the_table_the_report_and_both_files(report):
    d, p = report
    for name in REPORT_FILES:
        assert (d / name).stat().st_size > 500, name
    assert f"created folder {d}" in p.stderr and "wrote" in p.stdout
    rows = {r[0]: r for r in csv.reader(open(d / "summary.csv"))}
    assert rows["quantity"] == ["quantity", "unit", "FC", "BSJ"]
    for col in (2, 3):
        assert float(rows["peak force"][col]) == pytest.approx(4000.0, abs=2.0)
        # the tracker path agrees with the specimen's own cage pose within its noise
        assert float(rows["axial subsidence at peak (tracker)"][col]) == pytest.approx(
            float(rows["axial subsidence at peak (cage pose)"][col]), abs=0.2)
        assert float(rows["rotational subsidence at peak (tracker)"][col]) == pytest.approx(
            float(rows["rotational subsidence at peak (cage pose)"][col]), abs=0.1)
    page = (d / "report.html").read_text()
    for name in (FIGURES["axial"], FIGURES["rotation"], "fc.h5", "bsj.h5", "summary.csv"):
        assert name in page
    assert "CF-Issa" in page and "success" in page


def test_the_figures_plot_both_setups_against_force_with_units(report, tmp_path):
    d, _ = report
    curves = [curves_from_file(d / "fc.h5"), curves_from_file(d / "bsj.h5")]
    fig = plot_subsidence(curves, tmp_path / "f.png")
    rows = {r[0]: r for r in csv.reader(open(d / "summary.csv"))}
    for key, ylabel, row in (("axial", "Axial subsidence (mm)", "axial subsidence at peak (tracker)"),
                             ("rotation", "Rotational subsidence (deg)",
                              "rotational subsidence at peak (tracker)")):
        panel = fig.panels[key]
        assert panel["xlabel"] == "Axial force (N)" and panel["ylabel"] == ylabel
        assert list(panel["lines"]) == ["FC (force control)", "BSJ (ball-and-socket joint)"]
        for col, xy in zip((2, 3), panel["lines"].values()):
            k = np.argmax(xy[:, 0])
            assert xy[k, 0] == pytest.approx(4000.0, abs=2.0)
            assert xy[k, 1] == pytest.approx(float(rows[row][col]), abs=1e-3)
            # from the reference (after the pre-load): the curves start near zero
            assert abs(xy[0, 1]) < 0.25
    # both cages sink into the foam as the load rises
    for xy in fig.panels["axial"]["lines"].values():
        assert xy[np.argmax(xy[:, 0]), 1] > 1.0


def test_compare_refuses_an_existing_report_before_any_work(report, capsys):
    d, _ = report
    before = (d / "fc.h5").stat().st_mtime_ns
    rc, _, err = main(capsys, "compare", "--speedup", "100", "--out", str(d))
    assert rc == 2 and "--out" in err and "overwrite" in err
    assert (d / "fc.h5").stat().st_mtime_ns == before


def test_plot_and_score_rerate_recorded_runs(report, tmp_path, capsys):
    d, _ = report
    fig = tmp_path / "sub" / "two.png"
    rc, out, err = main(capsys, "plot", str(d / "fc.h5"), str(d / "bsj.h5"), "--out", str(fig))
    assert rc == 0 and fig.stat().st_size > 10_000 and "created folder" in err
    assert main(capsys, "plot", str(d / "fc.h5"), "--out", str(fig))[0] == 2
    rc, out, _ = main(capsys, "score", str(d / "fc.h5"), str(d / "fc.h5"), "--json")
    same = json.loads(out)
    assert same["axial_subsidence_mm"]["cora"] == pytest.approx(1.0)
    assert same["axial_subsidence_mm"]["rmse"] == 0.0
    other = json.loads(main(capsys, "score", str(d / "fc.h5"), str(d / "bsj.h5"), "--json")[1])
    a = other["axial_subsidence_mm"]
    assert 0.0 < a["cora"] < 1.0 and a["rmse"] > 0.0
    assert other["force_range_n"][1] == pytest.approx(4000.0, abs=2.0)
    rc, _, err = main(capsys, "score", str(d / "fc.h5"), str(tmp_path / "missing.h5"))
    assert rc == 2 and "missing.h5" in err
