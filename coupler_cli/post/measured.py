"""The lattice's measured constants for the analytical references (``[post] constants``).

    [post]
    constants = "affine"      # default: E(E0, alpha), nu(alpha), b (the uniform-strain estimate)
    constants = "measured"    # the lattice's own constants on the run's mesh

Either way the post-processors compute the errors against both sets and write both
into ``errors.json`` (the cylinder only where the run recorded its mesh, :func:`wanted`);
``constants`` chooses the primary one (the ``times`` of ``errors.json``, profiles,
figures). The measured constants come from
:mod:`coupler_cli.calibrate` (exact sparse drained virtual tests, elastic law) on the
mesh the run used, for the case's E0, alpha, b; they are cached in the run folder as
``constants_measured.json`` (keyed by the mesh fingerprint, the material and the
supports), so that ``mldpm-post`` re-runs are cheap. Which constant each reference
takes, and why: ``docs/calibration.md`` (Measured constants in the references).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

#: the values of ``[post] constants``
CHOICES = ("affine", "measured")
CACHE = "constants_measured.json"
#: bump when a test changes, so that old caches are recomputed
VERSION = 1


def read_option(sec) -> str:
    """``[post] constants`` of a ``[post]`` section (CaseError naming the key)."""
    return sec.get_str("constants", "affine", choices=CHOICES)


def recorded_mesh(out_dir: Path) -> Path | None:
    """The mesh file the run in ``out_dir`` recorded (``summary.json`` mesh_path), if any."""
    summ = Path(out_dir) / "summary.json"
    if summ.is_file():
        p = json.loads(summ.read_text()).get("mesh_path")
        if p and Path(p).is_file():
            return Path(p)
    return None


def wanted(source: str, out_dir: Path) -> bool:
    """Whether to compute the measured set: always for ``constants = "measured"``, and
    beside the affine one whenever the run recorded its mesh (every ``mldpm-run``
    folder); a folder without one (hand-made) is not worth a mesh build."""
    return source == "measured" or recorded_mesh(out_dir) is not None


def run_mesh(case, out_dir: Path):
    """The mesh the run in ``out_dir`` used (``summary.json`` mesh_path), else the case's."""
    from mesh_gen import read_mesh

    p = recorded_mesh(out_dir)
    if p is not None:
        return read_mesh(p)
    from mesh_gen.cache import mesh_for_case

    return mesh_for_case(case)[0]


def cached(out_dir: Path, test: str, key: dict, compute: Callable[[], dict]) -> dict:
    """``compute()`` of virtual test ``test``, from ``out_dir/constants_measured.json`` when
    its key (mesh fingerprint, material, supports, :data:`VERSION`) is the same."""
    path = Path(out_dir) / CACHE
    key = {**key, "version": VERSION}
    data = {}
    if path.is_file():
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError:
            data = {}
    entry = data.get(test)
    if isinstance(entry, dict) and entry.get("key") == key:
        return entry["result"]
    result = compute()
    data[test] = {"key": key, "result": result}
    if path.parent.is_dir():
        path.write_text(json.dumps(data, indent=1) + "\n")
    return result


def _material_key(mesh, E0: float, alpha: float, b: float) -> dict:
    return {
        "mesh": mesh.fingerprint,
        "n_facets": int(mesh.facets.n),
        "E0": float(E0),
        "alpha": float(alpha),
        "b": float(b),
    }


def isotropic(out_dir: Path, mesh, E0: float, alpha: float, b: float) -> dict:
    """The kinematic test's isotropic E, nu, K, G, H and the free specimen's b_eff
    (:func:`coupler_cli.calibrate.measure`), cached."""

    def go():
        from coupler_cli.calibrate import measure

        m = measure(mesh, E0, alpha, b, oedometer=False)
        c = m.measured
        return {
            "E": c.E,
            "nu": c.nu,
            "K": c.K,
            "G": c.G,
            "H": c.H,
            "b_eff": m.biot_effective if b > 0.0 else 0.0,
            "seconds": m.seconds,
        }

    return cached(out_dir, "isotropic", _material_key(mesh, E0, alpha, b), go)


def column(out_dir: Path, mesh, bcs, top: str, col, E0: float, alpha: float, b: float) -> dict:
    """The supported column's H and b_m (:func:`coupler_cli.calibrate.column.column_constants`,
    the case's own ``[[mech.bc]]``, pressure on ``top``), cached."""

    def go():
        from coupler_cli.calibrate.column import column_constants

        return column_constants(
            mesh, bcs, top, col.normal, col.L, col.top_nodes, E0, alpha, b
        ).as_dict()

    key = {
        **_material_key(mesh, E0, alpha, b),
        "top": top,
        "bcs": [[bc.set, list(bc.components)] for bc in bcs],
    }
    return cached(out_dir, "column", key, go)
