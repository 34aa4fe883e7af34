"""A damaged mesh file is never used silently (issue 13.2).

The issue's attack: ``/facets/projected_area`` or ``/flow/face_area`` scaled by 10 in
the cached file, or a block zeroed in the middle of a dataset, passed the reader (its
fingerprint covers coordinates, diameters and tet nodes only) and the run ended "ok"
with a settlement 0.90 off. Every dataset now carries a sha256 verified on each read:

* a damaged file given by the user is a clear error naming the dataset;
* a damaged file in the cache is rebuilt, with a note.
"""

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from reference.cases import prism_mesh_toml

from mesh_gen import build_mesh, read_mesh, write_mesh
from mesh_gen.cache import mesh_for_case
from mesh_gen.io import GROUPS, MeshChecksumError
from mldpm_case import Case

REPO = Path(__file__).resolve().parent.parent
COARSE = prism_mesh_toml((0.3, 0.1, 0.1), seed=3, d_min=0.02, d_max=0.04)


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(Case.from_text(COARSE))


def _every_dataset(path):
    with h5py.File(path, "r") as h5:
        names = []
        h5.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
    return names


def _scale(name, factor):
    def edit(h5):
        h5[name][...] = h5[name][()] * factor

    return edit


def _zero_block(name):
    def edit(h5):
        a = h5[name][()]
        n = a.shape[0]
        a[n // 3 : n // 3 + max(1, n // 10)] = 0
        h5[name][...] = a

    return edit


@pytest.mark.slow
def test_every_dataset_is_covered(mesh, tmp_path):
    """Each dataset, flipped by one value, is refused naming that dataset."""
    path = write_mesh(mesh, tmp_path / "mesh.h5")
    names = _every_dataset(path)
    assert len(names) >= sum(len(g.__dataclass_fields__) for g in GROUPS.values())
    for name in names:
        p = write_mesh(mesh, tmp_path / "one.h5")
        with h5py.File(p, "r+") as h5:
            a = h5[name][()]
            flat = a.reshape(-1)
            if flat.size == 0:
                continue
            flat[flat.size // 2] = flat[flat.size // 2] + 1
            h5[name][...] = a
        with pytest.raises(MeshChecksumError) as info:
            read_mesh(p)
        assert info.value.dataset == f"/{name}"
        assert f"/{name} does not match its checksum" in str(info.value)


@pytest.mark.parametrize(
    "edit, dataset",
    [
        (_scale("facets/projected_area", 10.0), "/facets/projected_area"),
        (_scale("flow/face_area", 10.0), "/flow/face_area"),
        (_zero_block("facets/normal"), "/facets/normal"),
        (_zero_block("flow/volume"), "/flow/volume"),
    ],
)
def test_user_given_damaged_file_is_an_error_naming_the_dataset(mesh, tmp_path, edit, dataset):
    path = write_mesh(mesh, tmp_path / "mesh.h5")
    with h5py.File(path, "r+") as h5:
        edit(h5)
    with pytest.raises(MeshChecksumError, match=dataset):
        read_mesh(path)


def test_damaged_cache_file_is_rebuilt_with_a_note(tmp_path, capsys):
    case = Case.from_text(COARSE)
    mesh, path = mesh_for_case(case, cache_dir=tmp_path)
    with h5py.File(path, "r+") as h5:
        _scale("facets/projected_area", 10.0)(h5)
    again, path2 = mesh_for_case(case, cache_dir=tmp_path)
    assert path2 == path
    err = capsys.readouterr().err
    assert "rebuilding the cached mesh" in err and "/facets/projected_area" in err
    np.testing.assert_array_equal(again.facets.projected_area, mesh.facets.projected_area)
    read_mesh(path)  # the rebuilt file is whole


def test_mldpm_mech_with_a_damaged_mesh_names_it(mesh, tmp_path):
    """The solver's command line: exit code 3 (bad input), the dataset named, no traceback."""
    path = write_mesh(mesh, tmp_path / "mesh.h5")
    with h5py.File(path, "r+") as h5:
        _scale("flow/face_area", 10.0)(h5)
    case = tmp_path / "case.toml"
    demo = (REPO / "cases" / "demo.toml").read_text()
    case.write_text(demo)
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "mech_solver",
            str(case),
            "--mesh",
            str(path),
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
    )
    assert p.returncode == 3, p.stderr
    assert "/flow/face_area does not match its checksum" in p.stderr
    assert "Traceback" not in p.stderr
