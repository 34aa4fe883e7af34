"""Write a large coupled case for the scale run of docs/scaling.md (issue 15.3).

``cases/terzaghi_mode1.toml`` with aggregates ``--d-min`` .. 2 d_min (default 1.55 mm:
about 14 M facets, 1.17 M tets on the 0.1 x 0.1 x 0.5 m prism), Jacobi, ``--steps``
sync points over a short ``t_sim`` (a few hundred explicit steps), one output, no
``[post]`` (the Terzaghi reference needs the full consolidation time)::

    python benchmarks/scale_case.py /tmp/scale.toml
    mldpm-run /tmp/scale.toml --check
    MLDPM_CACHE=... python benchmarks/terzaghi_run.py /tmp/scale.toml --out RUN   # memory.json

``terzaghi_run.py`` samples every process's RSS; its Terzaghi report at the end fails
for lack of ``errors.json`` (no ``[post]``), after ``memory.json`` is written.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def scale_case(d_min: float, n_sync: int, t_sim: float) -> str:
    t = (REPO / "cases" / "terzaghi_mode1.toml").read_text()
    t = t[: t.index("[sweep]")]
    t = t.replace("d_min = 0.010", f"d_min = {d_min:g}").replace(
        "d_max = 0.020", f"d_max = {2 * d_min:g}"
    )
    t = t.replace('name = "terzaghi_mode1"', 'name = "scale"')
    t = re.sub(
        r"(?m)^(scheme|acceleration|tol|max_iterations|reuse|relaxation"
        r"|on_max_iterations|stabilization)\s*=.*\n",
        "",
        t,
    )
    t = re.sub(r"(?m)^t_sim\s*=.*$", f"t_sim = {t_sim:g}", t)
    t = re.sub(r"(?m)^n_sync\s*=.*$", f"n_sync = {n_sync}", t)
    t = re.sub(r"(?m)^output_times\s*=.*$", f"output_times = [{t_sim:g}]", t)
    t = re.sub(r"(?m)^rise_time\s*=.*$", f"rise_time = {t_sim / 2:g}", t)
    t = t.replace("[coupling]\n", '[coupling]\nscheme = "jacobi"\n', 1)
    i = t.index("[post]")
    j = t.find("\n[", i + 1)
    return t[:i] + (t[j + 1 :] if j > 0 else "")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out")
    ap.add_argument("--d-min", type=float, default=0.00155, help="smallest aggregate [m]")
    ap.add_argument("--n-sync", type=int, default=4)
    ap.add_argument("--t-sim", type=float, default=1.0e-4, help="[s, mech time]")
    a = ap.parse_args(argv)
    Path(a.out).write_text(scale_case(a.d_min, a.n_sync, a.t_sim))
    print(a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
