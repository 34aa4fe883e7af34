"""Every ``.xdmf`` the project writes opens in real XDMF readers with every field and time.

The files (tests/xdmf_samples.py): the mesh export of test_mech_case's prism, the
``mech.xdmf`` of a 3-frame standalone ``mldpm-mech`` run on it, the ``flow.xdmf`` of
a 3-frame standalone flow run on a 4x2x2 lattice. What a reader must show is taken
from the data themselves (the mesh, ``mech.h5``, ``flow.h5``), not from the XDMF:

* VTK's ``vtkXdmfReader`` (the ``vtk`` wheel; it ships the XDMF 2 reader only, the
  one ParaView calls "XDMF Reader"): every grid, its point and cell counts, every
  attribute's name, centring and number of components, the time steps, and the values
  at every time step equal to the HDF5 data bitwise (they are the same doubles);
* ParaView's three readers, ``XDMFReader``, ``Xdmf3ReaderS`` and ``Xdmf3ReaderT``,
  through ``xvfb-run -a pvbatch tests/paraview/check_xdmf.py`` (skipped, saying why,
  where pvbatch or xvfb-run is absent): the same names, counts, components and times,
  and per time step the sum of every array equal to the data's within
  1e-12 x sum |values| (the script adds in another order);
* a rebuild at once (a resumed run) writes the frame-by-frame text to the byte.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest
from xdmf_samples import write_samples

from mesh_gen.io import read_mesh
from mesh_gen.xdmf import Series, TimeSeries

vtk = pytest.importorskip("vtk", reason="the test extra installs vtk (pip install -e .[test])")
from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402
from vtkmodules.vtkIOXdmf2 import vtkXdmfReader  # noqa: E402

CHECK = Path(__file__).parent / "paraview" / "check_xdmf.py"


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    return write_samples(tmp_path_factory.mktemp("xdmf"))


def expected(name: str, path: Path) -> tuple[list[float], dict]:
    """(times, {grid: (n_points, n_cells, {field: (center, [array per time])})})."""
    d = path.parent
    if name == "mesh":
        m = read_mesh(d / "mesh.h5")
        p, t, f, b, fl = m.particles, m.tets, m.facets, m.boundary_faces, m.flow
        set_id = np.full(b.n, -1.0)
        for i, k in enumerate(sorted(m.face_sets)):  # the export numbers sets by name
            set_id[np.asarray(m.face_sets[k], dtype=np.int64)] = i
        grids = {
            "particles": (
                p.n,
                p.n,
                {
                    "diameter": ("point", p.diameter),
                    "cell_volume": ("point", p.cell_volume),
                    "boundary_node": ("point", p.diameter == 0.0),
                },
            ),
            "tets": (p.n, t.n, {"volume": ("cell", t.volume)}),
            "facets": (
                3 * f.n,
                f.n,
                {
                    "area": ("cell", f.area),
                    "projected_area": ("cell", f.projected_area),
                    "tet": ("cell", f.tet),
                    "n": ("cell", f.normal),
                },
            ),
            "boundary_faces": (
                p.n,
                b.n,
                {"set_id": ("cell", set_id), "normal": ("cell", b.normal)},
            ),
            "flow": (
                fl.node_coords.shape[0],
                fl.n_elements,
                {
                    "area": ("cell", fl.area),
                    "length": ("cell", fl.length),
                    "boundary_face": ("cell", fl.boundary_face),
                },
            ),
        }
        return [], {
            g: (n, c, {k: (cen, [np.asarray(v, dtype=float)]) for k, (cen, v) in fs.items()})
            for g, (n, c, fs) in grids.items()
        }
    if name == "mech":
        with h5py.File(d / "mech.h5") as h5:
            n, nf = h5["mesh/coords"].shape[0], h5["mesh/facet_triangles"].shape[0]
            times = list(h5["time"][:])
            grids = {
                "mech": (
                    n,
                    n,
                    {
                        k: ("point", list(h5[f"particles/{k}"][:]))
                        for k in ("displacement", "rotation")
                    },
                ),
                "facets": (
                    3 * nf,
                    nf,
                    {
                        k: ("cell", list(h5[f"facets/{k}"][:]))
                        for k in ("strain", "traction", "crack_opening", "damage")
                    },
                ),
            }
        return times, grids
    with h5py.File(d / "flow.h5") as h5:
        n = h5["lattice/node_coords"].shape[0]
        return list(h5["frames/time"][:]), {
            "flow": (n, n, {"p": ("point", list(h5["frames/pressure"][:]))})
        }


def components(a: np.ndarray) -> int:
    return 1 if a.ndim == 1 else a.shape[1]


def leaves(obj, out):
    if obj.IsA("vtkMultiBlockDataSet"):
        for i in range(obj.GetNumberOfBlocks()):
            leaves(obj.GetBlock(i), out)
    else:
        out.append(obj)
    return out


def arrays(obj) -> dict:
    res = {}
    for center, data in (("point", obj.GetPointData()), ("cell", obj.GetCellData())):
        for i in range(data.GetNumberOfArrays()):
            res[data.GetArrayName(i)] = (center, vtk_to_numpy(data.GetArray(i)))
    return res


def match(blocks: list[tuple[set, object]], grids: dict) -> dict:
    """Each expected grid to the one block carrying exactly its field names."""
    found = {}
    for g, (_n, _c, fields) in grids.items():
        hits = [b for names, b in blocks if names == set(fields)]
        assert len(hits) == 1, f"grid {g}: {len(hits)} blocks carry {sorted(fields)}"
        found[g] = hits[0]
    return found


@pytest.mark.parametrize("name", ["mesh", "mech", "flow"])
def test_vtk_xdmf_reader_every_field_and_time(samples, name):
    path = samples[name]
    times, grids = expected(name, path)
    r = vtkXdmfReader()
    r.SetFileName(str(path))
    r.UpdateInformation()
    info = r.GetOutputInformation(0)
    sdp = vtk.vtkStreamingDemandDrivenPipeline
    seen = list(info.Get(sdp.TIME_STEPS())) if info.Has(sdp.TIME_STEPS()) else []
    assert seen == pytest.approx(times, rel=1e-15)
    assert len(seen) == (3 if name != "mesh" else 0)
    n_checked = 0
    for k, t in enumerate(times or [None]):
        if t is None:
            r.Update()
        else:
            r.UpdateTimeStep(t)
        blocks = [(set(arrays(b)), b) for b in leaves(r.GetOutputDataObject(0), [])]
        assert len(blocks) == len(grids)
        for g, block in match(blocks, grids).items():
            n_pts, n_cells, fields = grids[g]
            assert (block.GetNumberOfPoints(), block.GetNumberOfCells()) == (n_pts, n_cells), g
            got = arrays(block)
            for f, (center, values) in fields.items():
                want = np.asarray(values[k])
                c, a = got[f]
                assert c == center, (g, f)
                assert a.shape == want.shape and components(a) == components(want), (g, f)
                assert np.array_equal(a, want), (g, f, t)
                n_checked += 1
    # fields x time steps: mesh 13 x 1, mech 6 x 3, flow 1 x 3
    assert n_checked == {"mesh": 13, "mech": 18, "flow": 3}[name]


def _pvbatch():
    missing = [p for p in ("pvbatch", "xvfb-run") if shutil.which(p) is None]
    if missing:
        pytest.skip(
            f"{' and '.join(missing)} not on PATH: ParaView's readers are checked "
            "where `apt-get install paraview xvfb` was run"
        )


@pytest.mark.slow
def test_paraview_three_readers_every_field_and_time(samples):
    _pvbatch()
    files = [str(samples[k]) for k in ("mesh", "mech", "flow")]
    res = subprocess.run(
        ["xvfb-run", "-a", "pvbatch", str(CHECK), *files],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert "Skipping unrecognized array type" not in res.stderr + res.stdout
    got = [
        json.loads(line.split(" ", 1)[1])
        for line in res.stdout.splitlines()
        if line.startswith("XDMFCHECK ")
    ]
    readers = ("XDMFReader", "Xdmf3ReaderS", "Xdmf3ReaderT")
    assert sorted((g["file"], g["reader"]) for g in got) == sorted(
        (f, r) for f in files for r in readers
    )
    for g in got:
        name = next(k for k in samples if str(samples[k]) == g["file"])
        times, grids = expected(name, samples[name])
        where = f"{name}.xdmf, {g['reader']}"
        assert g["times"] == pytest.approx(times, rel=1e-15), where
        blocks = [(set(b["point"]) | set(b["cell"]), b) for b in g["blocks"].values()]
        assert len(blocks) == len(grids), where
        for gname, b in match(blocks, grids).items():
            n_pts, n_cells, fields = grids[gname]
            assert (b["points"], b["cells"]) == (n_pts, n_cells), (where, gname)
            for f, (center, values) in fields.items():
                assert f in b[center], (where, gname, f, center)
                ncomp, sums = b[center][f]
                assert ncomp == components(np.asarray(values[0])), (where, gname, f)
                assert len(sums) == max(len(times), 1), (where, gname, f)
                for s, v in zip(sums, values, strict=True):
                    v = np.asarray(v, dtype=float)
                    assert abs(s - v.sum()) <= 1e-12 * np.abs(v).sum() + 1e-300, (
                        where,
                        gname,
                        f,
                        s,
                        v.sum(),
                    )


def test_rebuild_writes_what_frame_by_frame_wrote(samples, tmp_path):
    """A resumed run rebuilds the views and the .xdmf at once (TimeSeries.rebuild): the
    text is the frame-by-frame one to the byte and every view reads the same data."""
    src = samples["flow"].parent
    shutil.copy(src / "flow.h5", tmp_path / "flow.h5")
    with h5py.File(src / "flow.h5") as h5:
        n = h5["lattice/node_coords"].shape[0]
        times = list(h5["frames/time"][:])
    ts = TimeSeries(
        tmp_path / "flow.xdmf",
        tmp_path / "flow.h5",
        [
            Series(
                "flow",
                "flow_",
                "Polyvertex",
                n,
                "/lattice/node_coords",
                n,
                nodes_per_element=1,
                fields=(("p", "/frames/pressure", (n,), "Node"),),
            )
        ],
    )
    ts.rebuild(times)
    assert (tmp_path / "flow.xdmf").read_text() == samples["flow"].read_text()
    with h5py.File(src / "flow.vis.h5") as a, h5py.File(tmp_path / "flow.vis.h5") as b:
        for i in range(len(times)):
            key = f"frames/pressure/{i}"
            assert a[key].is_virtual and b[key].is_virtual
            assert np.array_equal(a[key][()], b[key][()])
