"""``mech.xdmf`` opens what ``mech.h5`` holds (issue 3, item 6).

A standalone ``mldpm-mech`` run of test_mech_case's small prism (3 output frames) is parsed
with ``xml.etree``:

* every HDF ``DataItem`` names a dataset of mech.h5 or mech.vis.h5 whose shape
  equals its ``Dimensions`` exactly (the XDMF is rewritten after each frame, so
  after the run it describes all frames);
* every attribute in the i-th grid of a temporal collection is a virtual dataset
  of mech.vis.h5 (mesh_gen.xdmf.TimeSeries) whose one source is frame i of the
  frame-first dataset of mech.h5 its ``<Information Name="source">`` names,
  selected exactly (bounds (i, 0, ..) to (i, n - 1, ..)), and which reads back
  ``ds[i]`` bitwise;
* the particle collection keeps its frames; the facet collection has one
  Triangle grid per frame at the frame's time, whose geometry is the mesh's
  facet vertices (bitwise) and which carries one attribute per facet field
  (strain, traction, crack_opening as vectors, damage as a scalar, per cell);
* ``[mech.output] facets = false`` writes no facet datasets and no facet grid.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
from test_mech_case import GOOD, MESH

from mech_solver.cli import run
from mesh_gen.build import build_mesh
from mesh_gen.io import write_mesh
from mldpm_case import Case

# test_mech_case's small prism and load, 3 output frames instead of 2
CASE = MESH + GOOD.replace("t_sim = 2.0e-5", "t_sim = 1.5e-5").replace(
    "n_sync = 2\nn_output = 2", "n_sync = 3\nn_output = 3"
)

FACET_FIELDS = {
    "strain": "Vector",
    "traction": "Vector",
    "crack_opening": "Vector",
    "damage": "Scalar",
}


@pytest.fixture(scope="module")
def mesh_file(tmp_path_factory):
    mesh = build_mesh(Case.from_text(CASE))
    return mesh, write_mesh(mesh, tmp_path_factory.mktemp("mesh") / "mesh.h5")


def _run(tmp_path, mesh_file, extra=""):
    case = tmp_path / "case.toml"
    case.write_text(CASE + extra)
    out = tmp_path / "out"
    run(str(case), str(mesh_file[1]), str(out), None)
    return out, ET.parse(out / "mech.xdmf").getroot()


def _dims(item):
    return tuple(int(x) for x in item.get("Dimensions").split())


def _dataset(files, item):
    fname, path = item.text.strip().split(":")
    assert fname in files, fname
    return files[fname][path]


def _collections(root):
    return {g.get("Name"): g for g in root.find("Domain").findall("Grid")}


def test_every_data_item_matches_its_dataset(tmp_path, mesh_file):
    out, root = _run(tmp_path, mesh_file)
    n_views = 0
    with h5py.File(out / "mech.h5") as h5, h5py.File(out / "mech.vis.h5") as vis:
        files = {"mech.h5": h5, "mech.vis.h5": vis}
        n_frames = h5["time"].shape[0]
        assert n_frames == 3
        for item in root.iter("DataItem"):
            assert item.get("Format") == "HDF"
            assert _dims(item) == _dataset(files, item).shape, item.text
        for col in _collections(root).values():
            frames = col.findall("Grid")
            assert len(frames) == n_frames
            for i, grid in enumerate(frames):
                for a in grid.findall("Attribute"):
                    item = a.find("DataItem")
                    view = _dataset(files, item)
                    assert item.text.startswith("mech.vis.h5:") and view.is_virtual
                    (src,) = view.virtual_sources()
                    source = a.find("Information").get("Value")
                    assert source == f"mech.h5:{src.dset_name}[{i}]"
                    assert src.file_name == "mech.h5"
                    ds = h5[src.dset_name]
                    lo, hi = src.src_space.get_select_bounds()
                    assert lo == (i, *[0] * (ds.ndim - 1))
                    assert hi == (i, *[d - 1 for d in ds.shape[1:]])
                    assert view.shape == ds.shape[1:]
                    assert np.array_equal(view[()], ds[i])
                    n_views += 1
    # 3 frames x (2 particle + 4 facet attributes)
    assert n_views == 3 * 6


def test_facet_grid_one_attribute_per_field_per_time(tmp_path, mesh_file):
    mesh = mesh_file[0]
    out, root = _run(tmp_path, mesh_file)
    cols = _collections(root)
    assert set(cols) == {"mech", "facets"}
    for c in cols.values():
        assert c.get("GridType") == "Collection" and c.get("CollectionType") == "Temporal"
    with h5py.File(out / "mech.h5") as h5:
        times = h5["time"][:]
        nf = mesh.facets.n
        assert np.array_equal(h5["mesh/facet_points"][:], mesh.facets.vertices.reshape(-1, 3))
        tri = h5["mesh/facet_triangles"][:]
        assert tri.shape == (nf, 3) and np.array_equal(tri.ravel(), np.arange(3 * nf))
    for name in ("mech", "facets"):
        frames = cols[name].findall("Grid")
        assert [float(g.find("Time").get("Value")) for g in frames] == pytest.approx(
            times, rel=1e-15
        )
    for i, g in enumerate(cols["facets"].findall("Grid")):
        topo = g.find("Topology")
        assert topo.get("TopologyType") == "Triangle" and int(topo.get("NumberOfElements")) == nf
        attrs = g.findall("Attribute")
        assert sorted(a.get("Name") for a in attrs) == sorted(FACET_FIELDS)
        for a in attrs:
            assert a.get("AttributeType") == FACET_FIELDS[a.get("Name")]
            assert a.get("Center") == "Cell"
            assert a.find("DataItem").text.strip() == f"mech.vis.h5:/facets/{a.get('Name')}/{i}"
    assert [a.get("Name") for a in cols["mech"].find("Grid").findall("Attribute")] == [
        "displacement",
        "rotation",
    ]


def test_no_facet_grid_when_facets_off(tmp_path, mesh_file):
    out, root = _run(tmp_path, mesh_file, "[mech.output]\nfacets = false\n")
    assert set(_collections(root)) == {"mech"}
    assert "/facets/" not in (out / "mech.xdmf").read_text()
    with h5py.File(out / "mech.h5") as h5:
        assert "facets" not in h5 and "facet_points" not in h5["mesh"]
        assert "particles/displacement" in h5
