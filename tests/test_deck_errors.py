"""Truncated and malformed deck files stop the import with a clear message.

Each test writes a corrupted copy of one deck file to ``tmp_path`` (a real deck
file where it exists, so the parsers see the real layout; nothing is
committed) and checks that the :class:`~mesh_gen.decks.DeckError` names the
file, the line number and what was expected there. Messages read
``<path>:<line>: expected ...``.
"""

import shutil

import pytest
from reference.paper_decks import paper_deck

from mesh_gen import decks


def _copy_family(src, dst_dir):
    """Copy a deck's files into dst_dir; returns the copied .inp path."""
    for role, f in decks.deck_files(src).items():
        shutil.copy(f, dst_dir / f.name)
        del role
    return dst_dir / src.name


def _raises_at(exc, path, line, *words):
    msg = str(exc.value)
    assert f"{path}:{line}:" in msg, msg
    for w in words:
        assert w in msg, msg


def _edit(path, lineno, new):
    lines = path.read_text().splitlines()
    lines[lineno - 1] = new
    path.write_text("\n".join(lines) + "\n")


def _line_of(path, text):
    for i, s in enumerate(path.read_text().splitlines(), start=1):
        if s.startswith(text):
            return i
    raise AssertionError(text)


@pytest.fixture()
def terzaghi_copy(tmp_path):
    return _copy_family(paper_deck("terzaghi"), tmp_path)


def test_particles_truncated(terzaghi_copy):
    p = terzaghi_copy.with_name("prism_100mmx500mm_particles.dat")
    lines = p.read_text().splitlines()
    p.write_text("\n".join(lines[:-10]) + "\n")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(terzaghi_copy)
    _raises_at(e, p, len(lines) - 10, "expected 1271 nodes", "truncated")


def test_particles_malformed_line(terzaghi_copy):
    p = terzaghi_copy.with_name("prism_100mmx500mm_particles.dat")
    n = _line_of(p, "100 ")
    _edit(p, n, "100 1.0 2.0 abc 0.0")
    with pytest.raises(decks.DeckError) as e:
        decks.read_particles_dat(p)
    _raises_at(e, p, n, "expected a coordinate", "'abc'")
    _edit(p, n, "100 1.0 2.0")
    with pytest.raises(decks.DeckError) as e:
        decks.read_particles_dat(p)
    _raises_at(e, p, n, "expected 'n x y z d' (5 numbers)")


def test_inp_truncated_before_elements(terzaghi_copy):
    lines = terzaghi_copy.read_text().splitlines()
    n = _line_of(terzaghi_copy, "*Element, type=VU4")
    terzaghi_copy.write_text("\n".join(lines[: n - 1]) + "\n")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(terzaghi_copy)
    _raises_at(e, terzaghi_copy, n - 1, "expected *Element, type=VU4", "truncated")


def test_inp_bad_element_and_node_lines(terzaghi_copy):
    n = _line_of(terzaghi_copy, "*Element, type=VU4") + 3
    _edit(terzaghi_copy, n, "3, 188, 172, 55")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(terzaghi_copy)
    _raises_at(e, terzaghi_copy, n, "type=VU4", "5 fields", "got 4")
    _edit(terzaghi_copy, n, "3, 188, 172, 55, 99999")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(terzaghi_copy)
    _raises_at(e, terzaghi_copy, n, "expected node ids in 1..1271")
    _edit(terzaghi_copy, n, "3, 188, 172, 55, 884")
    k = _line_of(terzaghi_copy, "*Node") + 5
    _edit(terzaghi_copy, k, "5, 100.0, 0.0")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(terzaghi_copy)
    _raises_at(e, terzaghi_copy, k, "*Node line 'id, x, y, z'")


def test_inp_bad_parameter_nset_and_step(terzaghi_copy):
    n = _line_of(terzaghi_copy, "Alpha1")
    _edit(terzaghi_copy, n, "Alpha1 = 0.3x")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(terzaghi_copy)
    _raises_at(e, terzaghi_copy, n, "the value of Alpha1")
    _edit(terzaghi_copy, n, "Alpha1 0.3")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(terzaghi_copy)
    _raises_at(e, terzaghi_copy, n, "expected 'name = value'")
    _edit(terzaghi_copy, n, "Alpha1 = 0.3")
    g = _line_of(terzaghi_copy, "*Nset, nset=AllLDPMnodes") + 1
    _edit(terzaghi_copy, g, "1271, 1, 1")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(terzaghi_copy)
    _raises_at(e, terzaghi_copy, g, "first <= last")
    _edit(terzaghi_copy, g, "1, 1271, 1")
    s = _line_of(terzaghi_copy, "*Dynamic, Explicit") + 1
    _edit(terzaghi_copy, s, "5.0e-7")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(terzaghi_copy)
    _raises_at(e, terzaghi_copy, s, "'time increment, time period'")


def test_particles_disagree_with_nodes(terzaghi_copy):
    p = terzaghi_copy.with_name("prism_100mmx500mm_particles.dat")
    n = _line_of(p, "10 ")
    _edit(p, n, "10 0.0 61.0 0.0 0.0")
    with pytest.raises(decks.DeckError, match=r"node 10 .* differs from \*Node 10"):
        decks.read_deck(terzaghi_copy)


def test_exchange_facet_mp_face_facets_edge_ele(terzaghi_copy):
    ex = terzaghi_copy.with_name("prism_100mmx500mm-edgeEle-exchangeMP.dat")
    lines = ex.read_text().splitlines()
    ex.write_text("\n".join(lines[:20]) + "\n")
    with pytest.raises(decks.DeckError) as e:
        decks.read_exchange_times(ex)
    _raises_at(e, ex, 20, "expected 198 exchange times", "truncated")

    fm = terzaghi_copy.with_name("prism_100mmx500mm_facetMP.dat")
    lines = fm.read_text().splitlines()
    fm.write_text("\n".join(lines[:1000]) + "\n")
    with pytest.raises(decks.DeckError) as e:
        decks.read_facet_mp(fm)
    _raises_at(e, fm, 1000, "expected 12 facet lines", "truncated")
    lines[20] = "Tet index: 7"
    fm.write_text("\n".join(lines) + "\n")
    with pytest.raises(decks.DeckError) as e:
        decks.read_facet_mp(fm)
    _raises_at(e, fm, 21, "expected 12 facet lines for tet 2, got 0")

    ff = terzaghi_copy.with_name("prism_100mmx500mm_faceFacets.dat")
    n = 40
    _edit(ff, n, "1 0 100 0 0 90 0 0 88.4")
    with pytest.raises(decks.DeckError) as e:
        decks.read_face_facets(ff)
    _raises_at(e, ff, n, "(10 numbers)", "got 9 fields")

    fl = terzaghi_copy.with_name("prism_100mmx500mm-edgeEle.inp")
    k = _line_of(fl, "*ELEMENT, TYPE=U1") + 2
    _edit(fl, k, "2, 795, x")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(terzaghi_copy)
    _raises_at(e, fl, k, "expected a node id (an integer)", "'x'")


def test_missing_companion(tmp_path):
    src = paper_deck("terzaghi")
    shutil.copy(src, tmp_path / src.name)
    with pytest.raises(decks.DeckError, match="prism_100mmx500mm_particles.dat"):
        decks.read_deck(tmp_path / src.name)


def test_hydrofrac_deck_is_a_fragment():
    """The public HydraulicFracturing .inp is a 157-line piece of the parameter
    block (no *Heading, *Node, *Element, sets or step): it must be refused at
    its first line of data, saying that it starts inside a *PARAMETER block."""
    p = paper_deck("hydrofrac")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(p)
    _raises_at(e, p, 15, "expected an Abaqus keyword line", "inside a *PARAMETER block")


def test_fragment_errors_in_delaunay_mode(tmp_path):
    """tets = "delaunay" accepts the headless parameter block, still with file:line
    errors for a bad value or a line in it that is not 'name = value'."""
    p = _copy_family(paper_deck("hydrofrac"), tmp_path)
    k = _line_of(p, "Alpha1")
    _edit(p, k, "Alpha1 = zero")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(p, tets="delaunay")
    _raises_at(e, p, k, "expected the value of Alpha1 (a number)", "'zero'")
    _edit(p, k, "0.5455, 1.0")
    with pytest.raises(decks.DeckError) as e:
        decks.read_deck(p, tets="delaunay")
    _raises_at(e, p, k, "expected 'name = value' in the *PARAMETER block", "'0.5455, 1.0'")
