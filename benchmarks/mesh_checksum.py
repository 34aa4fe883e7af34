"""Cost of the per-dataset sha256 of mesh.h5 (issue 13.2) on a read.

Run::

    python3 benchmarks/mesh_checksum.py

For the paper-resolution Terzaghi column (the paper's own deck, ``cases/paper_terzaghi.toml``,
if the decks folder is found; else our ``cases/terzaghi_mode1.toml``) and a prism of
about one million facets, writes the mesh once, then prints the file size, the wall
time of ``read_mesh`` (best of 3, which verifies every checksum), the time of the
checksums alone (``dataset_checksum`` over every array read) and their share of the
read; last, one JSON object with those figures.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from dataclasses import fields
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]
sys.path[:0] = [str(HERE.parent), str(HERE.parent / "tests")]

from reference.cases import prism_mesh_toml  # noqa: E402

from mesh_gen.build import build_mesh  # noqa: E402
from mesh_gen.io import GROUPS, dataset_checksum, read_mesh, write_mesh  # noqa: E402
from mldpm_case import Case  # noqa: E402

MILLION = prism_mesh_toml((0.1, 0.1, 0.6), seed=1, d_min=0.004, d_max=0.012, volume_fraction=0.6)


def _paper_mesh():
    from mesh_gen.cache import mesh_for_case

    try:
        case = Case.load(HERE.parent / "cases" / "paper_terzaghi.toml")
        return "paper Terzaghi deck", mesh_for_case(case)[0]
    except Exception as exc:  # no decks here: our own mesh of the same column
        print(f"(paper deck unavailable: {exc}; using cases/terzaghi_mode1.toml)")
        return "terzaghi_mode1", build_mesh(
            Case.load(HERE.parent / "cases" / "terzaghi_mode1.toml")
        )


def _arrays(mesh):
    for gname in GROUPS:
        part = getattr(mesh, gname)
        for f in fields(part):
            yield getattr(part, f.name)
    for gname in ("node_sets", "face_sets"):
        yield from getattr(mesh, gname).values()


def measure(label, mesh, folder: Path) -> dict:
    path = write_mesh(mesh, folder / f"{label.replace(' ', '_')}.h5")
    read_mesh(path)  # warm the page cache
    t_read = min(_timed(lambda: read_mesh(path)) for _ in range(3))
    back = read_mesh(path)
    t_sum = min(_timed(lambda: [dataset_checksum(a) for a in _arrays(back)]) for _ in range(3))
    nbytes = sum(a.nbytes for a in _arrays(back))
    row = {
        "mesh": label,
        "facets": int(mesh.facets.n),
        "tets": int(mesh.tets.n),
        "file_MB": round(path.stat().st_size / 1e6, 1),
        "arrays_MB": round(nbytes / 1e6, 1),
        "read_s": round(t_read, 4),
        "checksum_s": round(t_sum, 4),
        "checksum_share": round(t_sum / t_read, 3),
        "checksum_GB_per_s": round(nbytes / t_sum / 1e9, 2),
    }
    print(
        f"{label}: {row['facets']} facets, {row['file_MB']} MB; read_mesh {t_read:.3f} s, "
        f"of which checksums {t_sum:.3f} s ({100 * row['checksum_share']:.0f} %, "
        f"{row['checksum_GB_per_s']} GB/s)"
    )
    return row


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        label, mesh = _paper_mesh()
        rows.append(measure(label, mesh, Path(tmp)))
        rows.append(measure("1M-facet prism", build_mesh(Case.from_text(MILLION)), Path(tmp)))
    print(json.dumps({"benchmark": "mesh_checksum", "rows": rows}))


if __name__ == "__main__":
    main()
