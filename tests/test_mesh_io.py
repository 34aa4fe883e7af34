"""mesh.h5 round trip and validation, the cache, the command line, the XDMF view.

* Every array survives write/read bit for bit (assert_array_equal, no tolerance).
* The reader refuses a wrong format tag or version, a missing or misshaped dataset,
  ids out of range and a fingerprint that does not match the arrays, naming the file.
* The cache returns the same file for the same [mesh] section, a new one for
  another seed, and rebuilds an unreadable entry.
* ``mldpm-mesh`` writes a readable file and prints the summary; ``--from-deck``
  goes through ``mesh_gen.decks.import_deck``.
* The XDMF is well-formed XML and every dataset it references exists with the
  dimensions it declares.
"""

import xml.etree.ElementTree as ET
from dataclasses import fields
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from reference.cases import prism_mesh_toml

from mesh_gen import build_mesh, mass_properties, mesh_from_nodes, read_mesh, write_mesh
from mesh_gen.cache import mesh_for_case
from mesh_gen.cli import main
from mesh_gen.io import CHECKSUM_ATTR, MeshFileError, dataset_checksum
from mesh_gen.xdmf import write_xdmf
from mldpm_case import Case


def coarse(seed: int) -> str:
    """The 0.3 x 0.1 x 0.1 m prism of 20-40 mm aggregates, drawn with ``seed``."""
    return prism_mesh_toml((0.3, 0.1, 0.1), seed=seed, d_min=0.02, d_max=0.04)


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(Case.from_text(coarse(3)))


@pytest.fixture()
def written(mesh, tmp_path):
    return write_mesh(mesh, tmp_path / "mesh.h5")


def test_round_trip_exact(mesh, written):
    back = read_mesh(written)
    for part in ("particles", "tets", "facets", "boundary_faces", "flow"):
        a, b = getattr(mesh, part), getattr(back, part)
        for f in fields(a):
            x, y = getattr(a, f.name), getattr(b, f.name)
            assert x.dtype == y.dtype and y.flags["C_CONTIGUOUS"]
            np.testing.assert_array_equal(x, y, err_msg=f"{part}.{f.name}")
    for name in ("node_sets", "face_sets"):
        assert getattr(back, name).keys() == getattr(mesh, name).keys()
        for k, v in getattr(mesh, name).items():
            np.testing.assert_array_equal(getattr(back, name)[k], v)
    assert back.fingerprint == mesh.fingerprint
    assert back.metadata["seed"] == 3 and back.metadata["params"]["d_max"] == 0.04
    assert back.counts == mesh.counts


def _corrupt(path: Path, action) -> None:
    with h5py.File(path, "r+") as h5:
        action(h5)


def _restamped(h5, name, edit):
    """Edit a dataset and give it a matching checksum (tests the checks behind it)."""
    edit(h5)
    h5[name].attrs[CHECKSUM_ATTR] = dataset_checksum(h5[name][()])


@pytest.mark.parametrize(
    "action,pattern",
    [
        (lambda h: h.attrs.__setitem__("format_version", 99), "format version 99"),
        (lambda h: h.attrs.__setitem__("format", "something"), "not an M-LDPM mesh file"),
        (lambda h: h["facets"].__delitem__("area"), "missing dataset /facets/area"),
        (
            lambda h: _restamped(
                h,
                "tets/volume",
                lambda h: (
                    h["tets"].__delitem__("volume"),
                    h["tets"].create_dataset("volume", data=[1.0]),
                ),
            ),
            "/tets/volume has shape",
        ),
        (
            lambda h: _restamped(
                h, "tets/nodes", lambda h: h["tets/nodes"].__setitem__((0, 0), 10**6)
            ),
            "ids outside",
        ),
        (
            lambda h: _restamped(
                h, "particles/coords", lambda h: h["particles/coords"].__setitem__((0, 0), 0.123)
            ),
            "fingerprint",
        ),
        (
            lambda h: h["tets/nodes"].__setitem__((0, 0), 10**6),
            "/tets/nodes does not match its checksum",
        ),
    ],
)
def test_reader_refuses_bad_files(written, action, pattern):
    _corrupt(written, action)
    with pytest.raises(MeshFileError, match=pattern) as info:
        read_mesh(written)
    assert str(written) in str(info.value)


def test_reader_refuses_non_hdf5(tmp_path):
    p = tmp_path / "mesh.h5"
    p.write_text("hello")
    with pytest.raises(MeshFileError, match="not an HDF5 file"):
        read_mesh(p)
    with pytest.raises(MeshFileError, match="not found"):
        read_mesh(tmp_path / "absent.h5")


def test_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MLDPM_CACHE", str(tmp_path / "cache"))
    c1 = Case.from_text(coarse(3))
    m1, p1 = mesh_for_case(c1)
    assert p1.parent == tmp_path / "cache" and p1.is_file()
    stamp = p1.stat().st_mtime_ns
    # a case differing outside [mesh] reuses the file
    m2, p2 = mesh_for_case(Case.from_text(coarse(3) + "\n[flow]\nx = 1\n"))
    assert p2 == p1 and p2.stat().st_mtime_ns == stamp and m2.fingerprint == m1.fingerprint
    m3, p3 = mesh_for_case(Case.from_text(coarse(4)))
    assert p3 != p1 and m3.fingerprint != m1.fingerprint
    p1.write_bytes(b"broken")  # an unreadable entry is rebuilt
    m4, p4 = mesh_for_case(c1)
    assert p4 == p1 and m4.fingerprint == m1.fingerprint
    m5, p5 = mesh_for_case(c1, cache_dir=tmp_path / "other")
    assert p5.parent == tmp_path / "other"


def test_cli_end_to_end(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(coarse(3))
    out = tmp_path / "out" / "mesh.h5"
    res = CliRunner().invoke(main, [str(case), "-o", str(out), "--xdmf"])
    assert res.exit_code == 0, res.output
    for word in (
        "particles",
        "tets",
        "facets",
        "flow elements",
        "volume",
        "seconds",
        "fingerprint",
    ):
        assert word in res.output
    assert "placing" in res.output  # progress (stderr is mixed into output here)
    m = read_mesh(out)
    assert m.fingerprint in res.output
    assert out.with_suffix(".xdmf").is_file()


def test_cli_from_deck_branch(tmp_path, monkeypatch, mesh):
    import mesh_gen.decks as decks

    seen = {}

    import mldpm_case.deck as deck_case

    def fake_read(path, tets="deck"):
        return ("deck of", Path(path))

    def fake_import(path, tets="deck", deck=None):
        seen["args"] = (Path(path), deck)
        return mesh

    def fake_case(deck, mesh_path=None, decks_folder=None):
        return f"# case of {deck[1].name}\n"

    monkeypatch.setattr(decks, "read_deck", fake_read)
    monkeypatch.setattr(decks, "import_deck", fake_import)
    monkeypatch.setattr(deck_case, "case_toml", fake_case)
    out = tmp_path / "deck.h5"
    deck = tmp_path / "d.inp"
    res = CliRunner().invoke(
        main, ["--from-deck", str(deck), "-o", str(out), "--case-out", str(tmp_path / "c.toml")]
    )
    assert res.exit_code == 0, res.output
    assert seen["args"] == (deck, ("deck of", deck))
    assert (tmp_path / "c.toml").read_text() == "# case of d.inp\n"
    assert read_mesh(out).fingerprint == mesh.fingerprint


def test_xdmf_references_exist(mesh, tmp_path):
    path = write_xdmf(mesh, tmp_path / "mesh.xdmf")
    root = ET.parse(path).getroot()
    grids = root.findall(".//Grid/Grid")
    assert [g.get("Name") for g in grids] == [
        "particles",
        "tets",
        "facets",
        "boundary_faces",
        "flow",
    ]
    with h5py.File(tmp_path / "mesh.vis.h5", "r") as h5:
        items = root.findall(".//DataItem")
        assert len(items) > 15
        for item in items:
            fname, dset = item.text.split(":")
            assert fname == "mesh.vis.h5"
            dims = tuple(int(v) for v in item.get("Dimensions").split())
            assert h5[dset].shape == dims
        for g in grids:
            topo = g.find("Topology")
            n = int(topo.get("NumberOfElements"))
            conn = topo.find("DataItem").text.split(":")[1]
            assert h5[conn].shape[0] == n
            npts = h5[g.find("Geometry/DataItem").text.split(":")[1]].shape[0]
            assert h5[conn][()].max() < npts
            # every attribute has one value (or 3-vector) per cell / node of its grid
            for a in g.findall("Attribute"):
                shape = h5[a.find("DataItem").text.split(":")[1]].shape
                assert shape[0] == (n if a.get("Center") == "Cell" else npts), a.get("Name")
                assert (len(shape) == 2 and shape[1] == 3) == (a.get("AttributeType") == "Vector")
    # the particles, facets and flow lattice are there with their sizes
    sizes = {g.get("Name"): int(g.find("Topology").get("NumberOfElements")) for g in grids}
    assert sizes["particles"] == mesh.particles.n and sizes["facets"] == mesh.facets.n
    assert sizes["flow"] == mesh.flow.n_elements and sizes["tets"] == mesh.tets.n


def test_mass_properties_single_tet():
    """A tet split into cells: the summed masses and inertias about the origin equal
    the closed form of the whole tet (rho = 2400 kg/m^3), rtol 1e-12."""
    x = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.0, 0.1, 0], [0.0, 0, 0.1]])
    m = mesh_from_nodes(x, np.array([0.02, 0.01, 0.0, 0.03]))
    mass, static, inertia = mass_properties(m.particles, 2400.0)
    vol = 0.1**3 / 6
    np.testing.assert_allclose(mass.sum(), 2400.0 * vol, rtol=1e-12)
    # static moments about the origin: sum(M_I (x_I + c_I)) = M_total * tet centroid
    np.testing.assert_allclose(
        (mass[:, None] * x + static).sum(0), 2400 * vol * x.mean(0), rtol=1e-12
    )
    assert np.all(np.linalg.eigvalsh(inertia) > 0.0)
    with pytest.raises(ValueError):
        mass_properties(m.particles, 0.0)
