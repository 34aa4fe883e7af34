"""Mesh-generation speed on the Terzaghi prism (0.1 x 0.1 x 0.5 m, as cases/terzaghi_mode1.toml) at three aggregate sizes.

Run::

    python3 benchmarks/mesh_gen.py            # d = 20..40, 10..20 (the shipped size), 5..10 mm

Prints one line per size (particles, tets, facets, flow elements, seconds), then one
line per paper deck found in the decks folder ($MLDPM_DECKS, see docs/interop.md):
the import time of ``mesh_gen.decks.import_deck`` (parse the deck files, convert to
SI, build facets, cells and flow lattice; the HydraulicFracturing fragment with
``tets="delaunay"``), and, last, one JSON object with those figures. Times are wall
times after a warm-up run that loads the numba kernels from their cache.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

# this file is called mesh_gen.py: keep its folder off the import path so that
# "import mesh_gen" finds the package, not this script
HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]
sys.path[:0] = [str(HERE.parent), str(HERE.parent / "tests")]

from reference.cases import prism_mesh_toml  # noqa: E402

from mesh_gen import build_mesh, decks  # noqa: E402
from mldpm_case import Case  # noqa: E402


def case_text(d_min: float, d_max: float) -> str:
    """The 0.1 x 0.1 x 0.5 m prism of aggregates d_min..d_max [m]."""
    return prism_mesh_toml((0.1, 0.1, 0.5), seed=1, d_min=d_min, d_max=d_max, volume_fraction=0.56)


SIZES = [(0.02, 0.04), (0.01, 0.02), (0.005, 0.01)]


def run(d_min: float, d_max: float) -> dict:
    case = Case.from_text(case_text(d_min, d_max))
    t0 = time.perf_counter()
    mesh = build_mesh(case)
    seconds = time.perf_counter() - t0
    c = mesh.counts
    return {
        "d_min": d_min,
        "d_max": d_max,
        "aggregates": mesh.metadata["n_aggregates"],
        "particles": c["particles"],
        "tets": c["tets"],
        "facets": c["facets"],
        "flow_elements": c["flow_elements"],
        "seconds": round(seconds, 3),
    }


def import_decks() -> list[dict]:
    rows = []
    for key, rel in decks.PAPER_DECKS.items():
        path = decks.deck_dir() / rel
        if not path.is_file():
            print(f"deck {rel}: not found under {decks.deck_dir()} (set MLDPM_DECKS)", flush=True)
            continue
        tets = "delaunay" if key == "hydrofrac" else "deck"
        t0 = time.perf_counter()
        mesh = decks.import_deck(path, tets=tets)
        seconds = time.perf_counter() - t0
        c = mesh.counts
        rows.append(
            {
                "deck": rel,
                "tets_from": tets,
                "particles": c["particles"],
                "tets": c["tets"],
                "facets": c["facets"],
                "flow_elements": c["flow_elements"],
                "seconds": round(seconds, 3),
            }
        )
        print(
            f"deck {rel} (tets: {tets}): {c['particles']:6d} particles, {c['tets']:7d} tets, "
            f"{c['facets']:8d} facets, {c['flow_elements']:7d} flow elements, "
            f"{seconds:7.2f} s",
            flush=True,
        )
    return rows


def main() -> None:
    build_mesh(Case.from_text(case_text(0.02, 0.04)))  # warm-up (numba cache)
    rows = []
    for d_min, d_max in SIZES:
        r = run(d_min, d_max)
        rows.append(r)
        print(
            f"d = {1e3 * d_min:4.0f}..{1e3 * d_max:4.0f} mm: {r['aggregates']:6d} aggregates, "
            f"{r['particles']:6d} particles, {r['tets']:7d} tets, {r['facets']:8d} facets, "
            f"{r['flow_elements']:7d} flow elements, {r['seconds']:7.2f} s",
            flush=True,
        )
    deck_rows = import_decks()
    print(
        json.dumps(
            {
                "benchmark": "mesh_gen",
                "specimen": "prism 0.1 x 0.1 x 0.5 m",
                "runs": rows,
                "decks": deck_rows,
            }
        )
    )


if __name__ == "__main__":
    main()
