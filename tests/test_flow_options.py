"""The two ``[flow]`` options of the original element, term by term.

On the structured lattice of tests/test_flow_terms.py (3 x 2 x 2 cells, 20
interior and 32 boundary-layer elements, random pressures, strains and growing
openings), both variants:

* ``boundary_layer = "uncoupled"``: the boundary-layer elements get ``V_c = 0``
  and ``A kappa_c = 0``, every interior element keeps its crack state bit for
  bit; the residual is the naive twin's (tests/reference/flow_reference.py)
  with those crack states zeroed and the strain term ``b V_1 de_v1`` of the
  boundary-layer elements removed, rtol 1e-12 (the same sums in another order,
  as the twin test), and the Jacobian that of central differences of it
  (1e-6 of the largest entry, as there). The change is not empty: the rows of
  the tets on a boundary move by more than 1e-3 of the largest residual.
* ``crack_storage = "once"``: the storage of each node drops by exactly
  ``b dV_c`` of its element sides (full variant; ``V_1 (g_1 b dV_c1/V_1 +
  g_2 b dV_c2/V_2)`` for the averaged one), rtol 1e-12 of the largest storage
  entry; the Jacobian is unchanged bit for bit (the term has no pressure in it).
* Mass: with every combination, the full variant's stored volume summed over
  the nodes equals the change of ``flow_solver.solver.fluid_content`` over the
  step, rtol 1e-10 (the state function that the mass balance of a run uses).
* Defaults: the kernel's outputs, the crack state and the fluid content are
  bit-identical to the code before the options (SHA-256 of the arrays, taken
  on this machine from commit 0610e3d with the same inputs; numba IEEE mode,
  no fastmath).
* The case reader: the defaults, and a misspelt choice refused naming the key.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from numpy.testing import assert_allclose
from reference import flow_reference as ref

import flow_solver.assembly as fa
from flow_solver.model import strain_volume
from flow_solver.solver import fluid_content
from mldpm_case import Case, CaseError

MAT = dict(b=0.7, M_b=2e9, K_f=3e7, kappa_0=1e-15, mu_f=1e-3, p_0=1e5)


def _inputs(seed=1):
    rng = np.random.default_rng(seed)
    g, pat = ref.small_lattice()
    op_old = rng.uniform(-1e-5, 2e-5, g.n_facets)
    op_new = op_old + rng.uniform(0, 1e-5, g.n_facets)
    p_old = rng.uniform(0, 2e6, g.n_nodes)
    p = rng.uniform(0, 2e6, g.n_nodes)
    ev_old = rng.normal(0, 1e-4, g.n_tets)
    ev_new = rng.normal(0, 1e-4, g.n_tets)
    return g, pat, (op_old, op_new), p_old, p, ev_old, ev_new


def _params(variant="full", **opts):
    return ref.kernel_params(MAT, variant, **opts)


def _step(g, ops, p_old, ev_old, ev_new, boundary_layer=0):
    vc_old, _ = fa.crack_state(g, ops[0], 0, boundary_layer)
    vc_new, kc = fa.crack_state(g, ops[1], 0, boundary_layer)
    return fa.StepInputs(
        p_old=p_old,
        ev_old=ev_old,
        ev_new=ev_new,
        vc_old=vc_old,
        vc_new=vc_new,
        crack_cond=kc,
        dt=3.0,
    )


def _run(variant, **opts):
    g, pat, ops, p_old, p, ev_old, ev_new = _inputs()
    kp = _params(variant, **opts)
    step = _step(g, ops, p_old, ev_old, ev_new, kp.boundary_layer)
    out = fa.assemble(g, pat, kp, step, p, symmetric=False)
    return g, pat, kp, step, p, {k: v.copy() for k, v in out.items()}


# ------------------------------------------------------------------ boundary layer
def test_boundary_layer_crack_state():
    g, _, ops, *_ = _inputs()
    vc, kc = fa.crack_state(g, ops[1])
    vc_u, kc_u = fa.crack_state(g, ops[1], 0, 1)
    bl = g.one_sided
    assert bl.sum() == 32 and (~bl).sum() == 20
    # the openings are there: most boundary-layer elements have an open crack
    assert np.count_nonzero(vc[bl, 0]) > 16 and np.count_nonzero(kc[bl]) > 16
    assert np.all(vc_u[bl] == 0.0) and np.all(kc_u[bl] == 0.0)
    assert np.array_equal(vc_u[~bl], vc[~bl]) and np.array_equal(kc_u[~bl], kc[~bl])


@pytest.mark.parametrize("variant", ["full", "averaged"])
def test_boundary_layer_drops_exactly_strain_and_crack_terms(variant):
    g, pat, kp, step, p, out = _run(variant, boundary_layer=1)
    bl = g.one_sided
    # expected: the twin with the boundary layer's crack state zeroed ...
    vc_old, vc_new, kc = step.vc_old.copy(), step.vc_new.copy(), step.crack_cond.copy()
    dev = np.zeros(g.n_nodes)
    dev[: g.n_tets] = step.ev_new - step.ev_old
    n1 = g.nodes[bl, 0]
    # ... and without b V_1 de_v1 (averaged: V_1 g_1 b de_v1, V_2 = 0) of its elements
    w = g.volume[bl, 0] * (g.g[bl, 0] if variant == "averaged" else 1.0)
    strain = np.zeros(g.n_nodes)
    np.add.at(strain, n1, MAT["b"] * w * dev[n1] / step.dt)

    def fun(pp):
        return (
            ref.residual(
                g,
                pat.active,
                MAT,
                pp,
                step.p_old,
                step.ev_old,
                step.ev_new,
                vc_old,
                vc_new,
                kc,
                step.dt,
                variant,
            )
            - strain
        )

    ref.assert_kernel_matches(out, pat, fun, p)
    # the option does change the rows of the boundary tets
    *_, out0 = _run(variant)
    moved = np.abs(out["residual"] - out0["residual"])[np.unique(n1)]
    assert moved.max() > 1e-3 * np.abs(out0["residual"]).max()


def test_boundary_layer_strain_volume():
    g, *_ = _inputs()
    v = strain_volume(g, _params())
    v_u = strain_volume(g, _params(boundary_layer=1))
    assert np.array_equal(v, g.node_volume)
    bl_vol = g.volume[g.one_sided, 0].sum()
    assert bl_vol > 0.1 * v.sum()
    assert_allclose(v_u.sum(), v.sum() - bl_vol, rtol=1e-13)
    assert np.all(v_u[: g.n_tets] > 0.0)


# ------------------------------------------------------------------ crack storage once
@pytest.mark.parametrize("variant", ["full", "averaged"])
def test_crack_storage_once_identity(variant):
    g, pat, kp, step, p, out0 = _run(variant)
    *_, out1 = _run(variant, crack_storage=1)
    dvc = step.vc_new - step.vc_old
    assert np.abs(dvc).max() > 0.0
    n1, n2 = g.nodes[:, 0], g.nodes[:, 1]
    b = MAT["b"]
    if variant == "full":
        s1, s2 = b * dvc[:, 0], b * dvc[:, 1]
    else:
        V = g.volume
        per_vol = np.zeros(g.n_elements)
        for side in (0, 1):
            has = V[:, side] > 0.0
            per_vol[has] += g.g[has, side] * b * dvc[has, side] / V[has, side]
        s1, s2 = V[:, 0] * per_vol, V[:, 1] * per_vol
    drop = np.zeros(g.n_nodes)
    np.add.at(drop, n1, s1)
    np.add.at(drop, n2[pat.active], s2[pat.active])
    scale = np.abs(out0["storage"]).max()
    assert_allclose(out0["storage"] - out1["storage"], drop, rtol=0, atol=1e-12 * scale)
    assert np.abs(drop).max() > 1e-3 * scale
    free = pat.free_nodes
    assert_allclose(
        (out0["residual"] - out1["residual"])[free],
        drop[free] / step.dt,
        rtol=0,
        atol=1e-12 * np.abs(out0["residual"]).max(),
    )
    assert np.array_equal(out0["data"], out1["data"])


# ------------------------------------------------------------------ mass, defaults
@pytest.mark.parametrize("boundary_layer,crack_storage", [(0, 0), (1, 0), (0, 1), (1, 1)])
def test_stored_volume_is_the_change_of_fluid_content(boundary_layer, crack_storage):
    g, pat, kp, step, p, out = _run(
        "full", boundary_layer=boundary_layer, crack_storage=crack_storage
    )
    change = fluid_content(g, kp, p, step.ev_new, step.vc_new) - fluid_content(
        g, kp, step.p_old, step.ev_old, step.vc_old
    )
    assert_allclose(out["storage"].sum(), change, rtol=1e-10)


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


#: SHA-256 (first 16 hex) of residual, data, flux, storage, magnitude, V_c, A kappa_c and the
#: two fluid contents, from the kernel of commit 0610e3d (before the options), same inputs
GOLDEN = {"full": "24d6d607dbe52cb5", "averaged": "9866d4a419910505"}


@pytest.mark.parametrize("variant", ["full", "averaged"])
def test_defaults_bit_identical_to_before(variant):
    g, pat, ops, p_old, p, ev_old, ev_new = _inputs()
    kp = _params(variant)  # no option given
    vc_old, _ = fa.crack_state(g, ops[0])
    vc_new, kc = fa.crack_state(g, ops[1])
    step = fa.StepInputs(
        p_old=p_old,
        ev_old=ev_old,
        ev_new=ev_new,
        vc_old=vc_old,
        vc_new=vc_new,
        crack_cond=kc,
        dt=3.0,
    )
    out = fa.assemble(g, pat, kp, step, p, symmetric=False)
    contents = [
        fluid_content(g, kp, p, ev_new, vc_new),
        fluid_content(g, kp, p_old, ev_old, vc_old),
    ]
    got = _digest(
        out["residual"],
        out["data"],
        out["flux"],
        out["storage"],
        out["magnitude"],
        vc_new,
        kc,
        np.array(contents),
    )
    assert got == GOLDEN[variant]


# ------------------------------------------------------------------ case reader
def _case(extra: str) -> Case:
    text = (
        open("cases/hydrofrac.toml")
        .read()
        .replace('conductance_area = "orthogonal"', 'conductance_area = "orthogonal"\n' + extra)
    )
    return Case.from_text(text, "opts.toml")


def test_reader_defaults_and_errors():
    from flow_solver.case import read_flow

    cfg = read_flow(_case(""))
    assert (cfg.boundary_layer, cfg.crack_storage) == ("coupled", "added")
    cfg = read_flow(_case('boundary_layer = "uncoupled"\ncrack_storage = "once"'))
    assert (cfg.boundary_layer, cfg.crack_storage) == ("uncoupled", "once")
    with pytest.raises(CaseError, match=r"opts.toml: \[flow\] boundary_layer: must be one of"):
        read_flow(_case('boundary_layer = "deck"'))
    with pytest.raises(CaseError, match=r"\[flow\] crack_storage: must be one of 'added', 'once'"):
        read_flow(_case('crack_storage = "single"'))
