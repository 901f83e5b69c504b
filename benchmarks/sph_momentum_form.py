"""One SPH rig run (benchmarks/sph_study.py) under a chosen momentum form.

    .venv/bin/python benchmarks/sph_momentum_form.py mass|volume fc|bsj N [sph_study options]

The same as `benchmarks/sph_study.py fc|bsj N --opt momentum_form=FORM [options]`
(SphOptions.momentum_form, which the run's JSON records under sph_options); its
--out names the JSON. Made the A/B in benchmarks/results/sph_momentum_form_ab_8.json
(then by setting the defaults' form for the process; the field gives the same runs).
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from sph_study import main  # noqa: E402

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in ("mass", "volume"):
        print(f"sph_momentum_form.py: error: momentum form = {sys.argv[1:2]} is invalid; "
              "allowed: mass | volume", file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[2:] + ["--opt", f"momentum_form={sys.argv[1]}"]))
