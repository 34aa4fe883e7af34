"""mesh.h5: the one reader and writer of the mesh file (layout in docs/mesh-format.md).

Layout (format version :data:`mesh_gen.mesh.MESH_FORMAT_VERSION`)::

    /                     attrs: format = "mldpm-mesh", format_version, fingerprint,
                                 seed, metadata (JSON string), counts (JSON string)
    /particles/<field>    the Particles dataclass fields
    /tets/<field>         Tets
    /facets/<field>       Facets
    /boundary_faces/<f>   BoundaryFaces
    /flow/<field>         FlowLattice
    /node_sets/<name>     sorted particle ids
    /face_sets/<name>     sorted boundary face ids

Dataset names are the dataclass field names, so the layout follows ``mesh.py``.
Every dataset carries its own checksum (attribute ``sha256``: of its dtype, shape
and bytes), written with it and verified on every read, so that an edited or
damaged array (a scaled ``/facets/projected_area``, a zeroed block) is found and
named (issue 13.2); the cost is measured by ``benchmarks/mesh_checksum.py``.

The reader checks the format tag and version, the checksums, that every field is
present with the shape the contract gives it, that ids are in range, and that the
stored fingerprint matches the arrays; anything else is a :class:`MeshFileError`
naming the file and the problem (:class:`MeshChecksumError` for a checksum).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import fields
from pathlib import Path

import h5py
import numpy as np

from mesh_gen.mesh import (
    MESH_FORMAT_VERSION,
    BoundaryFaces,
    Facets,
    FlowLattice,
    Mesh,
    Particles,
    Tets,
)
from mesh_gen.tessellation import fingerprint_arrays

FORMAT_TAG = "mldpm-mesh"
GROUPS = {
    "particles": Particles,
    "tets": Tets,
    "facets": Facets,
    "boundary_faces": BoundaryFaces,
    "flow": FlowLattice,
}
#: trailing shape of every field; the leading dimension is named by the group's count
TRAILING = {
    "particles": {
        "coords": (3,),
        "diameter": (),
        "cell_volume": (),
        "cell_centroid_offset": (3,),
        "cell_second_moment": (3, 3),
    },
    "tets": {"nodes": (4,), "volume": (), "tet_point": (3,)},
    "facets": {
        "particles": (2,),
        "tet": (),
        "vertices": (3, 3),
        "centroid": (3,),
        "area": (),
        "projected_area": (),
        "normal": (3,),
        "m": (3,),
        "l": (3,),
        "plane_normal": (3,),
        "edge_length": (),
    },
    "boundary_faces": {"nodes": (3,), "tet": (), "area": (), "normal": (3,), "centroid": (3,)},
    "flow": {
        "node_coords": (3,),
        "nodes": (2,),
        "boundary_face": (),
        "face_area": (),
        "face_normal": (3,),
        "direction": (3,),
        "length": (),
        "area": (),
        "half_length": (2,),
        "volume": (2,),
        "facets": (2, 3),
        "facet_length": (2, 3),
    },
}
# the flow group has two leading sizes: node_coords has n_flow_nodes rows
_LEADING_FIELD = {
    "particles": "coords",
    "tets": "nodes",
    "facets": "particles",
    "boundary_faces": "nodes",
    "flow": "nodes",
}


class MeshFileError(ValueError):
    """The file is not a readable mesh.h5 of this format version."""


class MeshChecksumError(MeshFileError):
    """A dataset does not match the checksum written with it: the file is damaged."""

    def __init__(self, msg: str, dataset: str):
        super().__init__(msg)
        #: the HDF5 path of the damaged dataset, e.g. "/facets/projected_area"
        self.dataset = dataset


CHECKSUM_ATTR = "sha256"


def dataset_checksum(arr: np.ndarray) -> str:
    """sha256 of an array's dtype, shape and bytes (C order) [hex]."""
    a = np.ascontiguousarray(arr)
    h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
    h.update(a.reshape(-1).view(np.uint8) if a.size else b"")
    return h.hexdigest()


def _read_dataset(path: Path, h5, name: str) -> np.ndarray:
    """The array at ``name``, verified against its stored checksum."""
    try:
        ds = h5[name]
        arr = ds[()]
        stored = ds.attrs.get(CHECKSUM_ATTR, None)
    except (OSError, KeyError, RuntimeError) as exc:
        raise MeshChecksumError(
            f"{path}: {name} cannot be read ({exc}); the file is damaged: "
            "regenerate it with mldpm-mesh",
            name,
        ) from None
    if isinstance(stored, bytes):
        stored = stored.decode()
    if stored is None:
        raise MeshChecksumError(
            f"{path}: {name} has no checksum; the file was not written by "
            "this version's writer or was edited: regenerate it with "
            "mldpm-mesh",
            name,
        )
    if dataset_checksum(arr) != stored:
        raise MeshChecksumError(
            f"{path}: {name} does not match its checksum; the file is "
            "damaged or was edited: regenerate it with mldpm-mesh",
            name,
        )
    return arr


def _json_default(o):
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_mesh(mesh: Mesh, path: str | Path) -> Path:
    """Write ``mesh`` to ``path`` (HDF5). Written to a temporary name and renamed,
    so a reader never sees a half-written file."""
    path = Path(path)
    make_dirs(path.parent)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.part")
    with h5py.File(tmp, "w") as h5:
        h5.attrs["format"] = FORMAT_TAG
        h5.attrs["format_version"] = MESH_FORMAT_VERSION
        h5.attrs["fingerprint"] = mesh.fingerprint
        h5.attrs["seed"] = int(mesh.metadata.get("seed", -1))
        h5.attrs["metadata"] = json.dumps(mesh.metadata, default=_json_default, sort_keys=True)
        h5.attrs["counts"] = json.dumps(mesh.counts)
        for gname in GROUPS:
            g = h5.create_group(gname)
            part = getattr(mesh, gname)
            for f in fields(part):
                _write_dataset(g, f.name, getattr(part, f.name))
        for gname in ("node_sets", "face_sets"):
            g = h5.create_group(gname)
            for name, ids in getattr(mesh, gname).items():
                _write_dataset(g, name, np.asarray(ids, dtype=np.int64))
    os.chmod(tmp, os.stat(tmp).st_mode & 0o755)  # never group/world-writable, whatever the umask
    os.replace(tmp, path)
    return path


def make_dirs(folder: str | Path, mode: int = 0o755) -> None:
    """``mkdir -p`` giving every folder it makes ``mode`` (under the umask): with
    ``Path.mkdir(parents=True)`` the parents get the umask's mode, 0777 under umask 000."""
    folder = Path(folder)
    missing = []
    while not folder.is_dir():
        missing.append(folder)
        folder = folder.parent
    for d in reversed(missing):
        try:
            d.mkdir(mode=mode)
        except FileExistsError:
            if not d.is_dir():
                raise


def _write_dataset(group, name: str, arr) -> None:
    ds = group.create_dataset(name, data=arr)
    ds.attrs[CHECKSUM_ATTR] = dataset_checksum(np.asarray(arr))


def read_mesh(path: str | Path, verify_fingerprint: bool = True) -> Mesh:
    """Read a mesh.h5 written by :func:`write_mesh`, validating it.

    Raises
    ------
    MeshFileError
        Not found, not HDF5, another format or version, missing or misshaped arrays,
        ids out of range, or a fingerprint that does not match the arrays;
        :class:`MeshChecksumError` (naming the dataset) for a damaged array.
    """
    path = Path(path)
    if not path.is_file():
        raise MeshFileError(f"{path}: mesh file not found")
    try:
        h5 = h5py.File(path, "r")
    except OSError as exc:
        raise MeshFileError(f"{path}: not an HDF5 file ({exc})") from None
    with h5:
        tag = h5.attrs.get("format", None)
        if isinstance(tag, bytes):
            tag = tag.decode()
        if tag != FORMAT_TAG:
            raise MeshFileError(
                f"{path}: not an M-LDPM mesh file (format attribute {tag!r}, "
                f"expected {FORMAT_TAG!r}); make one with mldpm-mesh"
            )
        version = int(h5.attrs.get("format_version", -1))
        if version != MESH_FORMAT_VERSION:
            raise MeshFileError(
                f"{path}: mesh format version {version}, this reader needs "
                f"{MESH_FORMAT_VERSION}; regenerate it with mldpm-mesh"
            )
        parts = {}
        sizes = {}
        for gname, cls in GROUPS.items():
            if gname not in h5:
                raise MeshFileError(f"{path}: missing group /{gname}")
            g = h5[gname]
            kwargs = {}
            for f in fields(cls):
                if f.name not in g:
                    raise MeshFileError(f"{path}: missing dataset /{gname}/{f.name}")
                kwargs[f.name] = _read_dataset(path, h5, f"/{gname}/{f.name}")
            lead = kwargs[_LEADING_FIELD[gname]].shape[0]
            sizes[gname] = lead
            for name, trailing in TRAILING[gname].items():
                arr = kwargs[name]
                n0 = arr.shape[0] if arr.ndim else -1
                expect_lead = n0 if (gname == "flow" and name == "node_coords") else lead
                if arr.shape != (expect_lead, *trailing):
                    raise MeshFileError(
                        f"{path}: /{gname}/{name} has shape {arr.shape}, "
                        f"expected ({expect_lead}, {', '.join(map(str, trailing))})"
                    )
            parts[gname] = cls(**kwargs)
        sets = {}
        for gname in ("node_sets", "face_sets"):
            sets[gname] = (
                {k: _read_dataset(path, h5, f"/{gname}/{k}") for k in h5[gname]}
                if gname in h5
                else {}
            )
        metadata = json.loads(h5.attrs.get("metadata", "{}"))
        fingerprint = h5.attrs.get("fingerprint", "")
        if isinstance(fingerprint, bytes):
            fingerprint = fingerprint.decode()
    mesh = Mesh(
        particles=parts["particles"],
        tets=parts["tets"],
        facets=parts["facets"],
        boundary_faces=parts["boundary_faces"],
        flow=parts["flow"],
        node_sets=sets["node_sets"],
        face_sets=sets["face_sets"],
        metadata=metadata,
        fingerprint=str(fingerprint),
    )
    _check_ranges(mesh, path, sizes)
    if verify_fingerprint:
        actual = fingerprint_arrays(mesh.particles.coords, mesh.particles.diameter, mesh.tets.nodes)
        if actual != mesh.fingerprint:
            raise MeshFileError(
                f"{path}: stored fingerprint {mesh.fingerprint[:12]}... does not "
                f"match the arrays ({actual[:12]}...); the file is corrupt or "
                "was edited"
            )
    return mesh


def _check_ranges(mesh: Mesh, path: Path, sizes: dict) -> None:
    n_p, n_t, n_f, n_b = (sizes[k] for k in ("particles", "tets", "facets", "boundary_faces"))
    checks = [
        ("/tets/nodes", mesh.tets.nodes, n_p),
        ("/facets/particles", mesh.facets.particles, n_p),
        ("/facets/tet", mesh.facets.tet, n_t),
        ("/boundary_faces/nodes", mesh.boundary_faces.nodes, n_p),
        ("/boundary_faces/tet", mesh.boundary_faces.tet, n_t),
        ("/flow/nodes", mesh.flow.nodes, mesh.flow.n_nodes),
    ]
    checks += [(f"/node_sets/{k}", v, n_p) for k, v in mesh.node_sets.items()]
    checks += [(f"/face_sets/{k}", v, n_b) for k, v in mesh.face_sets.items()]
    for name, arr, n in checks:
        if arr.size and (arr.min() < 0 or arr.max() >= n):
            raise MeshFileError(f"{path}: {name} holds ids outside 0..{n - 1}")
    if n_f != 12 * n_t:
        raise MeshFileError(f"{path}: {n_f} facets for {n_t} tets, expected 12 per tet")
    fl = mesh.flow.facets
    if fl.size and (fl.min() < -1 or fl.max() >= n_f):
        raise MeshFileError(f"{path}: /flow/facets holds ids outside -1..{n_f - 1}")
    if mesh.flow.n_nodes != n_t + n_b:
        raise MeshFileError(
            f"{path}: {mesh.flow.n_nodes} flow nodes, expected tets + boundary faces = {n_t + n_b}"
        )
