"""cases/hydrofrac_deck.toml and its options sweep read as the HydraulicFracturing deck
ran (grasslDisk-fracture.inp of kingyin3613/MLDPMcoupling-Abq).

* sigma_t = 2.1 MPa (TensileStrength1), the other law constants of
  cases/hydrofrac.toml (Table 3), free end faces (no ``[[mech.bc]]``: the deck's
  axial ``**Boundary`` is commented out).
* The bore: the deck's Amp-1 (0 -> 1 over 1e-2 s, then held) times P = 20 MPa,
  on the solid (mech time) and as the pore pressure (flow time = k_time x mech
  time, k_time = 9e6 the deck's TimeScalingFactor1): the two histories agree at
  every output time to 1e-12 of 20 MPa, rise to 10 MPa at 5 ms and hold 20 MPa
  from 10 ms to t_sim.
* The options sweep varies only ``[flow] boundary_layer`` / ``crack_storage``,
  ``[biot] b`` and the seed: every other read value equals the deck case's, and
  it stops at 4 ms (8 MPa) with the deck case's first 16 outputs and syncs.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import coupler_cli.cli  # noqa: F401  (registers every section reader)
import mldpm_case
from coupler_cli.sweep import sweep_variants

CASES = Path(__file__).resolve().parents[1] / "cases"


@pytest.fixture(scope="module")
def deck():
    return mldpm_case.load(CASES / "hydrofrac_deck.toml")


def test_material_and_supports(deck):
    table3 = mldpm_case.load(CASES / "hydrofrac.toml")
    assert deck.mech.material.sigma_t == 2.1e6 and table3.mech.material.sigma_t == 4.648e6
    for name in ("E0", "alpha", "l_t", "r_st", "n_t", "sigma_c0", "mu_0", "sigma_N0", "r_s"):
        assert getattr(deck.mech.material, name) == getattr(table3.mech.material, name), name
    assert len(deck.mech.bcs) == 0 and len(table3.mech.bcs) == 2


def test_bore_ramp_and_hold(deck):
    (load,) = [ld for ld in deck.mech.loads if ld.set == "inner"]
    (bc,) = [b for b in deck.flow.bcs if b.set == "inner"]
    sched = deck.coupling
    assert sched.k_time == 9.0e6
    t = np.concatenate([[0.0], sched.output_times])
    mech = load.value * load.history.value_at(t)
    flow = bc.history.value_at(t * sched.k_time)
    np.testing.assert_allclose(mech, flow, rtol=0, atol=1e-12 * 20e6)
    assert load.history.value(5e-3) * load.value == pytest.approx(10e6, rel=1e-12)
    held = t >= 1e-2
    assert held.sum() == 9 and np.all(mech[held] == 20e6)
    assert np.all(np.diff(mech[~held]) > 0.0)


def test_options_sweep_varies_only_the_options(deck):
    opts = mldpm_case.Case.load(CASES / "hydrofrac_deck_options.toml")
    variants = sweep_variants(opts)
    assert len(variants) == 12
    seen = set()
    for _values, doc in variants:
        cfg = mldpm_case.read_config(doc)
        f = cfg.flow
        assert (f.boundary_layer, f.crack_storage) in {("uncoupled", "added"), ("coupled", "once")}
        seen.add((f.boundary_layer, cfg.biot, cfg.mesh.seed))
        b = cfg.biot
        assert cfg.mech.material == replace(deck.mech.material, b=b) and len(cfg.mech.bcs) == 0
        assert f.bcs == deck.flow.bcs and f.material == replace(deck.flow.material, b=b)
        assert cfg.coupling.k_time == deck.coupling.k_time
        # stopped at 8 MPa: the deck case's first 16 outputs and syncs
        out = cfg.coupling.output_times
        assert out.size == 16 and cfg.coupling.t_sim == 4e-3
        np.testing.assert_array_equal(out, deck.coupling.output_times[:16])
        np.testing.assert_array_equal(
            cfg.coupling.sync_times, deck.coupling.sync_times[: cfg.coupling.sync_times.size]
        )
    assert len(seen) == 12
