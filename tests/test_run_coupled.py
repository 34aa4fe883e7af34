"""``mldpm-run`` with the REAL solvers over real FIFOs (``mech_solver``, ``flow_solver``).

One tiny mesh (prism 0.04 x 0.04 x 0.08 m, 56 particles, 170 tets, 2040 facets),
ten coupling steps, an elastic LDPM (``elastic_only``), each run a few seconds.
Every field is written at every sync point (``output_times`` = all sync times),
so the files show what crossed the interface at each step:

* ``mech.h5 /tets/pressure`` at t_k is the pressure the mechanics *held* over
  step k, which both schemes take from the flow's sync point k-1;
* the flow side records no strains, but with ``kappa_0 = 0`` (no flux, no crack:
  every tet point is a sealed undrained cell) its pressure is a known function
  of the strain it received: ``p = p_init - M_b b e_V`` (Eqs. 11-13), so
  ``flow.h5`` pressures show which mechanical step the flow saw.

Tolerances are stated per test. The mechanics is explicit and dynamic; its
mass damping (1e5 1/s, about 0.85 of critical for the first mode) lets each
coupling step (1e-4 s of mech time) decay the transients by about e^-5, which
bounds how quasi-static a frame is.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from reference.cases import prism_mesh_toml

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
T_SIM = 1.0e-3
N_SYNC = 10
P0 = 1.0e6  # [Pa] initial pore pressure of the undrained case
M_B = 1.0e10  # [Pa] Biot modulus
E0 = 3.0e10  # [Pa]
B = 0.5  # Biot coefficient of the coupled cases

MESH = prism_mesh_toml((0.04, 0.04, 0.08), seed=3, d_min=0.01, d_max=0.02, volume_fraction=0.4)


def mech_section(b, bcs, load=""):
    rows = "".join(f'[[mech.bc]]\nset = "{s}"\ncomponents = ["{c}"]\n' for s, c in bcs)
    return f"""
[biot]
b = {b}                         # Biot coefficient [-], shared by [mech] and [flow]

[mech.material]
rho_s = 2400.0
E0 = {E0}
alpha = 0.3
elastic_only = true
[mech.time]
mass_damping = 1.0e5
{rows}{load}"""


def coupling(scheme, k_time=1.0, n_sync=N_SYNC):
    """Coupling steps of 1e-4 s mech time each; a frame at every sync point."""
    t_sim = T_SIM * n_sync / N_SYNC
    outs = ", ".join(repr(float(t)) for t in np.linspace(0.0, t_sim, n_sync + 1))
    return f"""
[coupling]
t_sim = {t_sim}
k_time = {k_time}
n_sync = {n_sync}
scheme = "{scheme}"
output_times = [{outs}]
"""


def undrained_case(scheme):
    """No load, no flux: the flow's uniform initial pressure P0 expands the solid
    (rollers on left, front, bottom; the rest free), which lowers the pressure."""
    return (
        "[case]\nname = 'undrained'\n"
        + MESH
        + mech_section(B, [("left", "ux"), ("front", "uy"), ("bottom", "uz")])
        + f"""
[flow.material]
rho_f = 1000.0
mu_f = 1.0e-3
K_f = 2.2e9
kappa_0 = 0.0
M_b = {M_B}
[flow.initial]
p = {P0}
"""
        + coupling(scheme)
    )


def drained_case(scheme, b, n_sync=N_SYNC):
    """Uniaxial strain column (rollers on the sides, fixed base), top traction
    ramped 0 -> 1 MPa over the run; fluid pressure on the drained top ramped
    0 -> 0.1 MPa over the run (0.5 s of flow time); permeable (c = kappa M_b /
    mu = 1e-2 m^2/s for b = 0, so the front reaches tau = c t / 4L^2 = 0.2 by
    the end). ``n_sync`` coupling steps of 1e-4 s of mech time each, k_time
    chosen so that the run always spans 0.5 s of flow time."""
    t_sim = T_SIM * n_sync / N_SYNC
    load = f"""[[mech.load]]
kind = "pressure"
set = "top"
value = 1.0e6
history = "ramp"
rise_time = {t_sim}
"""
    return (
        "[case]\nname = 'drained'\n"
        + MESH
        + mech_section(
            b,
            [("left", "ux"), ("right", "ux"), ("front", "uy"), ("back", "uy"), ("bottom", "uz")],
            load,
        )
        + f"""
[flow.material]
rho_f = 1000.0
mu_f = 1.0e-3
K_f = 2.2e9
kappa_0 = 1.0e-15
M_b = {M_B}
[[flow.bc]]
set = "top"
kind = "pressure"
history = "ramp"
value = 1.0e5
rise_time = 0.5
"""
        + coupling(scheme, k_time=0.5 / t_sim, n_sync=n_sync)
    )


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    e = dict(
        os.environ, OPENBLAS_NUM_THREADS="1", MLDPM_CACHE=str(tmp_path_factory.mktemp("mesh-cache"))
    )
    e["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), e.get("PYTHONPATH", "")]))
    return e


def launch(env, tmp, name, text, cmd):
    case = tmp / f"{name}.toml"
    case.write_text(text)
    out = tmp / name
    p = subprocess.run(
        [sys.executable, "-m", *cmd(case, out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    return out, p.stderr


def mldpm_run(env, tmp, name, text):
    return launch(
        env, tmp, name, text, lambda case, out: ["coupler_cli", str(case), "--out", str(out)]
    )


def read(out):
    r = {}
    with h5py.File(out / "mech.h5") as m:
        r["t_mech"] = m["time"][...]
        r["u"] = m["particles/displacement"][...]
        r["ev"] = m["tets/volumetric_strain"][...]
        r["p_mech"] = m["tets/pressure"][...]
        nt = r["ev"].shape[1]
    with h5py.File(out / "flow.h5") as f:
        r["t_flow"] = f["frames/time"][...]
        r["p"] = f["frames/pressure"][:, :nt]
    return r


def read_one(out, role):
    path = out / f"{role}.h5"
    with h5py.File(path) as h:
        if role == "mech":
            return h["time"][...], h["particles/displacement"][...]
        return h["frames/time"][...], h["frames/pressure"][...]


@pytest.fixture(scope="module")
def undrained(env, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("undrained")
    return {
        s: (read(out), out, log)
        for s in ("jacobi", "gauss-seidel")
        for out, log in [mldpm_run(env, tmp, s, undrained_case(s))]
    }


@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel"])
def test_exchanged_fields_are_the_ones_each_side_computed(undrained, scheme):
    """Both directions of the interface, element by element.

    flow -> mech: the pressure mech held over step k is the flow's tet pressure
    of sync point k-1, bit for bit (raw float64 on the wire, no conversion).
    mech -> flow: p_flow(t_k) = P0 - M_b b e_V(t_j) per tet with j = k-1 for
    Jacobi (the flow steps with the previous mechanics) and j = k for
    Gauss-Seidel (mechanics leads); tolerance 1e-6 Pa, i.e. Newton's round-off
    on 1 MPa (the linear undrained step converges in one iteration), against a
    signal of ~2e5 Pa -- the wrong lag would miss by ~5e4 Pa.
    """
    r, out, log = undrained[scheme]
    n = N_SYNC + 1
    assert r["t_mech"].shape == (n,) and r["t_flow"].shape == (n,)
    np.testing.assert_allclose(r["t_mech"], np.linspace(0, T_SIM, n), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(r["p_mech"][1:], r["p"][:-1])
    assert np.all(r["p_mech"][0] == 0.0) and np.all(r["p"][0] == P0)
    lag = 1 if scheme == "jacobi" else 0
    j = np.maximum(np.arange(n) - lag, 0)
    np.testing.assert_allclose(r["p"], P0 - M_B * B * r["ev"][j], rtol=0, atol=1e-6)
    assert np.ptp(r["p"]) > 1e5
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["scheme"] == scheme
    assert set(s["wait_share"]) == {"mech", "flow"}
    assert all(0.0 <= v < 1.0 for v in s["wait_share"].values())
    assert "time waiting at sync points: mech" in log


def test_uniform_pressure_acts_as_b_p_on_the_facets(undrained):
    """A uniform pore pressure p with free faces is carried by the facets alone:
    each facet's total traction t_N - b p vanishes when e_N = b p / E0 (the facet
    normals are the edge directions, so an isotropic expansion gives e_N = e on
    every facet and no shear), i.e. e_V = 3 b p / E0 in every tet whatever the
    mesh. Checked per tet and frame against the pressure mech held: the dynamic
    transient left after a coupling step of 1e-4 s must be below 10 % of that
    step's change of the static answer 3 b dp_held / E0 (plus 1e-3 of e_V for
    steps without a change): e^-5 ~ 0.7 % for one damped mode, measured at most
    6.5 % in the worst tet, right after the 25 % drop of the held pressure,
    while a wrong factor (b, 2, sign) misses by 50 % or more. And the coupled undrained state
    p* = P0 / (1 + 3 M_b b^2 / E0) = 0.8 P0 to 0.5 % at the end (the staggered
    fixed point converges by the factor 3 M_b b^2/E0 = 0.25 per exchange).
    """
    for scheme in ("jacobi", "gauss-seidel"):
        r = undrained[scheme][0]
        static = 3 * B * r["p_mech"] / E0
        change = np.abs(np.diff(static, axis=0))
        dev = np.abs(r["ev"][1:] - static[1:])
        assert np.all(dev <= 0.1 * change + 1e-3 * static[1:]), (dev / (change + 1e-30)).max()
        p_star = P0 / (1 + 3 * M_B * B * B / E0)
        np.testing.assert_allclose(r["p"][-1], p_star, rtol=5e-3)
        assert np.all(r["ev"][-1] > 0)  # compression-positive p expands the solid


@pytest.fixture(scope="module")
def one_way(env, tmp_path_factory):
    """b = 0: coupled (both schemes) and one-way (mldpm-mech, mldpm-flow)."""
    tmp = tmp_path_factory.mktemp("drained")
    runs = {}
    for scheme in ("jacobi", "gauss-seidel"):
        out, _ = mldpm_run(env, tmp, f"{scheme}-b0", drained_case(scheme, 0.0))
        runs[scheme, 0.0, N_SYNC] = read(out)
    text = drained_case("jacobi", 0.0)
    for role, module in (("mech", "mech_solver"), ("flow", "flow_solver")):
        out, _ = launch(
            env,
            tmp,
            f"alone-{role}",
            text,
            lambda case, out, m=module: [m, str(case), "--out", str(out)],
        )
        runs["alone", role] = read_one(out, role)
    return runs


@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel"])
def test_b_zero_coupled_equals_the_one_way_runs(one_way, scheme):
    """With b = 0 neither side feels the other (no Biot force b p, no strain
    source b de_V; the elastic facets open no cracks), so the coupled run must
    reproduce the standalone ``mldpm-mech`` and ``mldpm-flow`` runs of the same
    case. Tolerance: 1e-9 relative -- the only difference allowed is round-off
    (a crack opening of ~1e-22 m from e_N - t_N/E0 changes the flow matrix by
    ~1e-60; measured: displacements identical, pressures 1.5e-16); a lag or a
    wrong field would show at the 1e-2 level."""
    t_m, u_alone = one_way["alone", "mech"]
    t_f, p_alone = one_way["alone", "flow"]
    r = one_way[scheme, 0.0, N_SYNC]
    np.testing.assert_array_equal(t_m, r["t_mech"])
    np.testing.assert_array_equal(t_f, r["t_flow"])
    np.testing.assert_allclose(r["u"], u_alone, rtol=0, atol=1e-9 * np.abs(u_alone).max())
    nt = r["p"].shape[1]
    np.testing.assert_allclose(r["p"], p_alone[:, :nt], rtol=0, atol=1e-9 * np.abs(p_alone).max())
    assert np.abs(u_alone).max() > 1e-7 and np.abs(p_alone[:, :nt]).max() > 1e4
