"""``[mesh] deck = "..."``: a case runs on a paper deck's mesh (docs/case-mesh.md).

What is checked:

* the deck form validates through the two entry points ``mldpm-run`` uses
  (``mesh_gen.validate_case``, ``mesh_gen.params.read_mesh_params``) and builds
  through ``mesh_gen.cache.mesh_for_case`` and ``build_mesh``: the 1DTerzaghi
  deck's 1,271 nodes / 5,710 tets (exact counts), with our set names;
* the cache is keyed by content: the second call reuses the file, and the same
  deck files under another folder (absolute path) map to the same cache file;
  a changed particle file makes a new one;
* bad input stops before any work with a message naming ``[mesh] deck``: a
  missing decks folder (naming ``$MLDPM_DECKS``), a missing file, a non-.inp
  path, a generation key beside ``deck``.

The tests that need the decks skip, saying why, when the folder is absent.
"""

import shutil

import pytest
from reference.paper_decks import paper_deck

import mesh_gen
from mesh_gen import decks, params
from mesh_gen.build import build_mesh
from mesh_gen.cache import mesh_for_case
from mldpm_case import Case, CaseError

TERZAGHI = decks.PAPER_DECKS["terzaghi"]


def _case(deck: str, extra: str = "") -> Case:
    return Case.from_text(f'[mesh]\ndeck = "{deck}"\n{extra}', path="case.toml")


@pytest.fixture
def deck_path():
    return paper_deck("terzaghi")


def test_deck_form_validates_and_builds_through_the_cache(deck_path, tmp_path):
    case = _case(TERZAGHI)
    p1 = mesh_gen.validate_case(case)
    p2 = params.read_mesh_params(case)
    assert isinstance(p1, params.DeckMeshParams) and p1 == p2
    assert p1.deck == str(deck_path.resolve())
    said = []
    mesh, path = mesh_for_case(case, cache_dir=tmp_path / "cache", progress=said.append)
    assert mesh.particles.n == 1271 and mesh.tets.n == 5710
    assert set(decks.PRISM_SETS) <= set(mesh.face_sets)
    assert mesh.metadata["params"] == p1.as_dict()
    assert any("importing deck" in m for m in said)
    said.clear()
    again, path2 = mesh_for_case(case, cache_dir=tmp_path / "cache", progress=said.append)
    assert path2 == path and again.fingerprint == mesh.fingerprint
    assert any("reusing cached mesh" in m for m in said)
    # build_mesh (the uncached path) gives the same mesh
    assert build_mesh(case).fingerprint == mesh.fingerprint


def test_cache_is_keyed_by_content_not_path(deck_path, tmp_path):
    copy = tmp_path / "elsewhere"
    copy.mkdir()
    for f in deck_path.parent.glob(f"{deck_path.stem}*"):
        shutil.copy(f, copy / f.name)
    a = params.read_mesh_params(_case(TERZAGHI))
    b = params.read_mesh_params(_case(str(copy / deck_path.name)))
    assert a.deck != b.deck and a.digest() == b.digest()
    _, pa = mesh_for_case(_case(TERZAGHI), cache_dir=tmp_path / "cache")
    _, pb = mesh_for_case(_case(str(copy / deck_path.name)), cache_dir=tmp_path / "cache")
    assert pa == pb
    part = copy / f"{deck_path.stem}_particles.dat"
    part.write_text(part.read_text() + "\n")  # same particles, other bytes: another key
    c = params.read_mesh_params(_case(str(copy / deck_path.name)))
    assert c.digest() != a.digest()


def test_missing_decks_folder_names_key_and_env(monkeypatch, tmp_path):
    monkeypatch.setenv("MLDPM_DECKS", str(tmp_path / "no-such-folder"))
    with pytest.raises(CaseError) as e:
        params.read_mesh_params(_case(TERZAGHI))
    msg = str(e.value)
    assert "case.toml: [mesh] deck" in msg and "$MLDPM_DECKS" in msg and "no-such-folder" in msg


def test_bad_deck_paths_and_keys(monkeypatch, tmp_path):
    monkeypatch.setenv("MLDPM_DECKS", str(tmp_path))
    with pytest.raises(CaseError, match=r"\[mesh\] deck: .*missing\.inp not found"):
        params.read_mesh_params(_case("missing.inp"))
    (tmp_path / "x.dat").write_text("1\n")
    with pytest.raises(CaseError, match=r"\[mesh\] deck: expected the deck's LDPM \.inp"):
        params.read_mesh_params(_case("x.dat"))
    (tmp_path / "lonely.inp").write_text("*Heading\n")
    with pytest.raises(CaseError, match=r"lonely_particles\.dat is not beside it"):
        params.read_mesh_params(_case("lonely.inp"))
    (tmp_path / "lonely_particles.dat").write_text("")
    with pytest.raises(CaseError, match=r"\[mesh\] seed: does not go with \[mesh\] deck"):
        params.read_mesh_params(_case("lonely.inp", "seed = 1\n"))
    with pytest.raises(CaseError, match=r"\[mesh\] geometry: missing; .*deck ="):
        params.read_mesh_params(Case.from_text("[mesh]\nseed = 1\n", path="case.toml"))


def test_from_deck_cli_writes_a_case_our_solvers_accept(deck_path, tmp_path, monkeypatch):
    """``mldpm-mesh --from-deck ... --case-out``: the case passes mldpm-run's validation
    and both solvers' validation against the mesh (set names, the explicit step against
    our stable limit), with the deck's values in SI (exact conversions, rtol 1e-12)."""
    from click.testing import CliRunner

    import flow_solver
    import mech_solver
    from coupler_cli.cli import DEFAULT_MODULES, validate
    from mesh_gen.cli import main

    monkeypatch.setenv("MLDPM_CACHE", str(tmp_path / "cache"))
    out, case_path = tmp_path / "mesh.h5", tmp_path / "terzaghi.toml"
    res = CliRunner().invoke(
        main, ["--from-deck", str(deck_path), "-o", str(out), "--case-out", str(case_path), "-q"]
    )
    assert res.exit_code == 0, res.output
    assert "top <- LeftNodes (loaded)" in res.output and "tets                 5710" in res.output
    case = Case.load(case_path)
    plan = validate(case, DEFAULT_MODULES)
    assert plan.mode == "two-way"
    mesh, _ = mesh_for_case(case)
    assert mesh.fingerprint == mesh_gen.read_mesh(out).fingerprint
    settings = mech_solver.validate_case(case, mesh)
    flow = flow_solver.validate_case(case, mesh)
    d = case.data
    assert d["mesh"] == {"deck": TERZAGHI}
    m = settings.material
    assert m.E0 == pytest.approx(2.15e10, rel=1e-12) and m.rho_s == pytest.approx(2460.0)
    assert m.alpha == 0.3 and m.b == 0.5 and m.elastic_only
    assert m.l_t == pytest.approx(0.2, rel=1e-12)  # 200 mm
    assert settings.time.dt == pytest.approx(5.0e-7, rel=1e-12)
    assert flow.material.kappa_0 == pytest.approx(1.97e-20, rel=1e-12)
    assert flow.material.M_b == pytest.approx(6.1728e10, rel=1e-12) and flow.material.b == 0.5
    assert [(b.set, b.kind) for b in flow.bcs] == [("top", "pressure")]
    assert flow.bcs[0].history(0.0) == pytest.approx(1.0e6)
    c = d["coupling"]
    # 198 exchanges at equal steps over the paper's t_sim = 0.05 s (mech time)
    assert c["t_sim"] == pytest.approx(0.05, rel=1e-12) and c["n_sync"] == 199
    assert c["k_time"] == pytest.approx(17.28e6, rel=1e-12)
    assert plan.schedule.sync_times.size == 200
    fixed = {b.set: b.components for b in settings.bcs}
    assert fixed["bottom"] == (0, 1, 2, 3, 4, 5)  # base clamped
    for side in ("left", "right", "front", "back", "top"):
        assert fixed[side] == (0, 1, 3, 4, 5)  # rollers: only uz free
    (load,) = settings.loads
    assert (load.set, load.kind, load.value) == ("top", "pressure", 0.0)
    assert load.history.value(0.01) == 1.0 and load.history.value(0.005) == 0.5


def test_tets_key(monkeypatch, tmp_path):
    monkeypatch.setenv("MLDPM_DECKS", str(tmp_path))
    (tmp_path / "d.inp").write_text("*Heading\n")
    (tmp_path / "d_particles.dat").write_text("")
    p = params.read_mesh_params(_case("d.inp", 'tets = "delaunay"\n'))
    assert p.tets == "delaunay" and p.as_dict()["tets"] == "delaunay"
    assert p.digest() != params.read_mesh_params(_case("d.inp")).digest()
    with pytest.raises(CaseError, match=r"\[mesh\] tets: must be one of 'deck', 'delaunay'"):
        params.read_mesh_params(_case("d.inp", 'tets = "qhull"\n'))
