"""The project's one XDMF writer: every ``.xdmf`` (mesh export, mech.xdmf, flow.xdmf).

An ``.xdmf`` is a small XML file naming HDF5 datasets; ParaView's three XDMF
readers (the legacy ``XDMFReader``, ``Xdmf3ReaderS``, ``Xdmf3ReaderT``) and VTK's
``vtkXdmfReader`` all open what this module writes, with every field and every
time step (tests/test_xdmf_readers.py, tests/test_xdmf_paraview.py).

Time series over frame-first results datasets (``mech.h5:/facets/strain`` is
``(n_frames, n_facets, 3)``): the Xdmf3 readers skip an attribute given as a
``HyperSlab`` of such a dataset ("Skipping unrecognized array type [None]": they
look at the item's number type before reading it, and a hyperslab has none until
read), and only the Xdmf3 readers understand the ``file.h5:/path|start:stride:
count:dims`` shorthand. So each frame of each field is an HDF5 *virtual dataset*
(no data copied) in a companion file ``<stem>.vis.h5`` beside the ``.xdmf``,
mapping frame i of the results dataset, and the ``.xdmf`` names those plain
datasets, which every reader reads (a point cloud also gets its vertex ids there:
the Xdmf3 readers make no cells of a ``Polyvertex`` without them). :class:`TimeSeries` keeps both files in step
with the results file, one frame at a time; the ``.xdmf`` is replaced atomically
after each frame, so a killed run leaves a readable one.

The mesh export (:func:`write_xdmf`) is one spatial collection with five grids over
a companion ``<stem>.vis.h5`` holding copies of the mesh arrays:

* ``particles`` -- one vertex per node; diameter, cell volume, boundary-node flag;
* ``tets`` -- the Delaunay tets; volume;
* ``facets`` -- the 12 facets of every tet as triangles; area, projected area,
  owning tet, edge unit vector n;
* ``boundary_faces`` -- the surface triangles; the id of their named face set
  (the names sorted, listed in a comment of the file; -1 for none), outward normal;
* ``flow`` -- the flow lattice as 2-node lines between flow nodes; projected area,
  length, boundary-face id (-1 inside).

Solvers read ``mesh.h5`` through :func:`mesh_gen.io.read_mesh`, never these files.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import h5py
import numpy as np

from mesh_gen.mesh import Mesh

# -- the XML ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Item:
    """One HDF5 dataset as an XDMF ``DataItem``: ``file:path`` of ``shape`` and ``dtype``."""

    file: str
    path: str
    shape: tuple[int, ...]
    dtype: np.dtype

    @classmethod
    def of(cls, file: str, path: str, arr) -> Item:
        return cls(file, path, tuple(arr.shape), np.dtype(arr.dtype))

    def element(self) -> ET.Element:
        kind = "Int" if np.issubdtype(self.dtype, np.integer) else "Float"
        e = ET.Element(
            "DataItem",
            Dimensions=" ".join(map(str, self.shape)),
            NumberType=kind,
            Precision=str(self.dtype.itemsize),
            Format="HDF",
        )
        e.text = f"{self.file}:{self.path}"
        return e


@dataclass(frozen=True)
class Field:
    """An attribute of a grid: ``values`` of shape (n,) (scalar) or (n, 3) (vector)."""

    name: str
    values: Item
    center: str  # "Node" or "Cell"
    source: str = ""  # where the values come from (an <Information>), "" for none


@dataclass(frozen=True)
class Grid:
    """One unstructured grid: a topology of ``n_elements`` cells over ``points``."""

    name: str
    topology: str  # XDMF TopologyType: Polyvertex, Polyline, Triangle, Tetrahedron
    n_elements: int
    points: Item  # (n_points, 3) coordinates
    connectivity: Item | None = None  # (n_elements, nodes per element); None: implicit
    nodes_per_element: int | None = None  # for Polyvertex / Polyline
    fields: tuple[Field, ...] = ()
    time: float | None = None

    def element(self) -> ET.Element:
        g = ET.Element("Grid", Name=self.name, GridType="Uniform")
        if self.time is not None:
            ET.SubElement(g, "Time", Value=f"{self.time:.17g}")
        topo = ET.SubElement(
            g, "Topology", TopologyType=self.topology, NumberOfElements=str(self.n_elements)
        )
        if self.nodes_per_element is not None:
            topo.set("NodesPerElement", str(self.nodes_per_element))
        if self.connectivity is not None:
            topo.append(self.connectivity.element())
        ET.SubElement(g, "Geometry", GeometryType="XYZ").append(self.points.element())
        for f in self.fields:
            kind = "Vector" if len(f.values.shape) == 2 else "Scalar"
            a = ET.SubElement(g, "Attribute", Name=f.name, AttributeType=kind, Center=f.center)
            if f.source:
                ET.SubElement(a, "Information", Name="source", Value=f.source)
            a.append(f.values.element())
        return g


def collection(name: str, grids: list[Grid], kind: str = "Temporal") -> ET.Element:
    """A ``Collection`` grid (``Temporal``: one grid per time; ``Spatial``: blocks)."""
    c = ET.Element("Grid", Name=name, GridType="Collection", CollectionType=kind)
    c.extend(g.element() for g in grids)
    return c


def _xml(e: ET.Element, level: int) -> str:
    """``e`` serialised on its own lines, indented as at depth ``level``."""
    ET.indent(e, level=level)
    return "  " * level + ET.tostring(e, encoding="unicode").strip() + "\n"


def _replace(path: Path, body: str) -> Path:
    """Write the document around ``body`` (the Domain's content) to ``path``, atomically."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(
        '<?xml version="1.0" ?>\n<Xdmf Version="3.0">\n  <Domain>\n'
        + body
        + "  </Domain>\n</Xdmf>\n"
    )
    tmp.replace(path)
    return path


def write_file(path: str | Path, grids: list[ET.Element], comment: str = "") -> Path:
    """Write an XDMF 3 file holding ``grids`` (collections or grids); atomic replace."""
    head = f"  <!-- {comment} -->\n" if comment else ""
    return _replace(Path(path), head + "".join(_xml(g, 2) for g in grids))


# -- time series over a results file ---------------------------------------------------


@dataclass(frozen=True)
class Series:
    """One temporal collection: a static mesh and fields taken frame by frame.

    ``fields``: (name, dataset of the results file, frame shape, center); the dataset is
    frame-first, ``(n_frames, *frame shape)``.
    """

    name: str
    frame_name: str  # grid i is called f"{frame_name}{i}"
    topology: str
    n_elements: int
    points: str  # dataset of the results file, (n_points, 3)
    n_points: int
    connectivity: tuple[str, tuple[int, ...], np.dtype] | None = None
    nodes_per_element: int | None = None
    fields: tuple[tuple[str, str, tuple[int, ...], str], ...] = field(default=())


class TimeSeries:
    """``<stem>.xdmf`` + ``<stem>.vis.h5`` over frame-first datasets of ``results``.

    Call :meth:`add_frame` after each frame the results file gained (and flushed);
    :meth:`rebuild` after frames were copied in at once (a resumed run).
    """

    def __init__(self, xdmf_path: str | Path, results: str | Path, series: list[Series]):
        self.path = Path(xdmf_path)
        self.results = Path(results).name
        self.vis = self.path.with_suffix(".vis.h5")
        self.series = list(series)
        self.times: list[float] = []
        self.rebuild(())

    def rebuild(self, times) -> None:
        """Views and ``.xdmf`` for frames 0..len(times)-1 (the results file has them)."""
        with h5py.File(self.vis, "w") as h5:
            h5.attrs["about"] = (
                f"virtual views of {self.results}, frame by frame, for "
                f"{self.path.name}, and the vertex ids of point clouds"
            )
            for s in self.series:
                if s.topology == "Polyvertex" and s.connectivity is None:
                    # the Xdmf3 readers make no cells of a Polyvertex without one
                    h5[f"{s.name}/vertex_ids"] = np.arange(s.n_points, dtype=np.int64)
        self.times = [float(t) for t in times]
        self._text: dict[str, list[str]] = {}
        if self.times:
            self._views(range(len(self.times)))
            self._write()

    def add_frame(self, t: float) -> None:
        self.times.append(float(t))
        self._views(range(len(self.times) - 1, len(self.times)))
        self._write()

    def _views(self, frames: range) -> None:
        with h5py.File(self.vis, "a") as h5:
            for i in frames:
                for s in self.series:
                    for _name, ds, shape, _c in s.fields:
                        key = f"{ds}/{i}"
                        if key in h5:
                            del h5[key]
                        layout = h5py.VirtualLayout(shape=shape, dtype="f8")
                        src = h5py.VirtualSource(self.results, ds, shape=(i + 1, *shape))
                        layout[...] = src[i]
                        h5.create_virtual_dataset(key, layout, fillvalue=np.nan)

    def _write(self) -> None:
        # a frame's grid never changes once written: each is serialised once
        h5, vis = self.results, self.vis.name
        f8 = np.dtype("f8")
        body = []
        for s in self.series:
            if s.connectivity is not None:
                conn = Item(h5, *s.connectivity)
            elif s.topology == "Polyvertex":
                conn = Item(vis, f"/{s.name}/vertex_ids", (s.n_points,), np.dtype(np.int64))
            else:
                conn = None
            points = Item(h5, s.points, (s.n_points, 3), f8)
            done = self._text.setdefault(s.name, [])
            for i in range(len(done), len(self.times)):
                grid = Grid(
                    f"{s.frame_name}{i}",
                    s.topology,
                    s.n_elements,
                    points,
                    conn,
                    s.nodes_per_element,
                    time=self.times[i],
                    fields=tuple(
                        Field(
                            name,
                            Item(vis, f"{ds}/{i}", shape, f8),
                            center,
                            source=f"{h5}:{ds}[{i}]",
                        )
                        for name, ds, shape, center in s.fields
                    ),
                )
                done.append(_xml(grid.element(), 3))
            body.append(
                f'    <Grid Name={quoteattr(s.name)} GridType="Collection" '
                'CollectionType="Temporal">\n' + "".join(done) + "    </Grid>\n"
            )
        _replace(self.path, "".join(body))


# -- the mesh export -------------------------------------------------------------------


def write_xdmf(mesh: Mesh, path: str | Path) -> Path:
    """Write ``path`` (``.xdmf``) and its data file ``<stem>.vis.h5``; return ``path``."""
    path = Path(path)
    data_path = path.with_suffix(".vis.h5")
    p, t, f, b, fl = mesh.particles, mesh.tets, mesh.facets, mesh.boundary_faces, mesh.flow
    names = sorted(mesh.face_sets)  # not dict order: a built and a re-read mesh agree
    set_id = np.full(b.n, -1, dtype=np.int64)
    for i, name in enumerate(names):
        set_id[np.asarray(mesh.face_sets[name], dtype=np.int64)] = i
    arrays = {
        "particles/coords": p.coords,
        "particles/ids": np.arange(p.n, dtype=np.int64),
        "particles/diameter": p.diameter,
        "particles/cell_volume": p.cell_volume,
        "particles/boundary_node": (p.diameter == 0.0).astype(np.int64),
        "tets/nodes": t.nodes,
        "tets/volume": t.volume,
        "facets/points": f.vertices.reshape(-1, 3),
        "facets/triangles": np.arange(3 * f.n, dtype=np.int64).reshape(-1, 3),
        "facets/area": f.area,
        "facets/projected_area": f.projected_area,
        "facets/tet": f.tet,
        "facets/normal": f.normal,
        "boundary_faces/nodes": b.nodes,
        "boundary_faces/set_id": set_id,
        "boundary_faces/normal": b.normal,
        "flow/coords": fl.node_coords,
        "flow/lines": fl.nodes,
        "flow/area": fl.area,
        "flow/length": fl.length,
        "flow/boundary_face": fl.boundary_face,
    }
    with h5py.File(data_path, "w") as h5:
        for k, v in arrays.items():
            h5.create_dataset(k, data=np.ascontiguousarray(v))
    h = data_path.name

    def item(key):
        return Item.of(h, "/" + key, np.asarray(arrays[key]))

    def fields(center, *pairs):
        return tuple(Field(name, item(key), center) for name, key in pairs)

    nodes = item("particles/coords")
    grids = [
        Grid(
            "particles",
            "Polyvertex",
            p.n,
            nodes,
            item("particles/ids"),
            1,
            fields(
                "Node",
                ("diameter", "particles/diameter"),
                ("cell_volume", "particles/cell_volume"),
                ("boundary_node", "particles/boundary_node"),
            ),
        ),
        Grid(
            "tets",
            "Tetrahedron",
            t.n,
            nodes,
            item("tets/nodes"),
            fields=fields("Cell", ("volume", "tets/volume")),
        ),
        Grid(
            "facets",
            "Triangle",
            f.n,
            item("facets/points"),
            item("facets/triangles"),
            fields=fields(
                "Cell",
                ("area", "facets/area"),
                ("projected_area", "facets/projected_area"),
                ("tet", "facets/tet"),
                ("n", "facets/normal"),
            ),
        ),
        Grid(
            "boundary_faces",
            "Triangle",
            b.n,
            nodes,
            item("boundary_faces/nodes"),
            fields=fields(
                "Cell", ("set_id", "boundary_faces/set_id"), ("normal", "boundary_faces/normal")
            ),
        ),
        Grid(
            "flow",
            "Polyline",
            fl.n_elements,
            item("flow/coords"),
            item("flow/lines"),
            2,
            fields(
                "Cell",
                ("area", "flow/area"),
                ("length", "flow/length"),
                ("boundary_face", "flow/boundary_face"),
            ),
        ),
    ]
    return write_file(
        path,
        [collection("mesh", grids, "Spatial")],
        comment=f"boundary_faces set_id: {', '.join(names)} (in this order)",
    )
