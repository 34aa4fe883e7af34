"""Jacobi vs Gauss-Seidel with the REAL solvers through ``mldpm-run`` (real FIFOs).

The poroelastic (b = 0.5) drained column of ``test_run_coupled.py`` is run in
both schemes with 10 and with 20 coupling steps (the flow time spanned and the
mech time per coupling step unchanged), four runs of a few seconds each; see
that module for the case and what is recorded.
"""

import numpy as np
import pytest
from test_run_coupled import N_SYNC, B, drained_case, env, mldpm_run, read  # noqa: F401

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def drained(env, tmp_path_factory):  # noqa: F811
    tmp = tmp_path_factory.mktemp("schemes")
    runs = {}
    for scheme in ("jacobi", "gauss-seidel"):
        for n in (N_SYNC, 2 * N_SYNC):
            out, _ = mldpm_run(env, tmp, f"{scheme}-n{n}", drained_case(scheme, B, n))
            runs[scheme, B, n] = read(out)
    return runs


def test_jacobi_and_gauss_seidel_agree_within_the_coupling_step_error(drained):
    """b = 0.5: the two schemes differ only in which mechanics the flow steps
    with (Jacobi: one coupling step older), a first-order splitting error, so
    their difference must be of the order of one coupling step's change of the
    fields (at most twice it; measured 0.94 for p, 0.07 for u) and must halve
    when the coupling step is halved (ratio in [0.3, 0.75] on the common
    frames; measured 0.57 for p and 0.53 for u) -- and must not vanish (> 1e-3
    of a step's change), else the schemes were not really run in different
    orders. Checked on the flow pressures and on the mech displacements."""
    n1, n2 = N_SYNC, 2 * N_SYNC
    for key in ("p", "u"):
        j1, g1 = drained["jacobi", B, n1][key], drained["gauss-seidel", B, n1][key]
        j2, g2 = drained["jacobi", B, n2][key][::2], drained["gauss-seidel", B, n2][key][::2]
        d1, d2 = np.abs(j1 - g1).max(), np.abs(j2 - g2).max()
        step = np.abs(np.diff(g1, axis=0)).max()
        assert 1e-3 * step < d1 <= 2.0 * step, (key, d1, step)
        assert 0.3 <= d2 / d1 <= 0.75, (key, d1, d2)
    # the coupling matters: the pressure is not the b = 0 one (peak 0.97e5 Pa)
    assert np.abs(drained["jacobi", B, n1]["p"]).max() > 1.3e5
