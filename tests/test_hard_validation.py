"""Validation refuses what it used to let through (issue 13.3), naming the key.

Each test is one mutant of the issue's 809-case attack that was accepted, or ended
in a traceback, or was reported under the wrong key: NaN and inf, magnitudes no
input can have, counts of 2^63, an aggregate fraction of 1, no ``[mesh]``, bad UTF-8
and deep nesting, a list where the post-processor reads a number, a specimen far
too large for the machine. All are CaseErrors raised before any work.
"""

from pathlib import Path

import pytest

from coupler_cli import cli
from coupler_cli.post import terzaghi
from ipc.schedule import Schedule
from mesh_gen import params as mesh_params
from mldpm_case import Case, CaseError

REPO = Path(__file__).resolve().parent.parent
DEMO = (REPO / "cases" / "demo.toml").read_text()


def _edit(old: str, new: str) -> str:
    assert DEMO.count(old) == 1, old
    return DEMO.replace(old, new)


def _refused(text: str, *words: str, validate=cli.validate) -> str:
    with pytest.raises(CaseError) as exc:
        validate(Case.from_text(text, "demo.toml"), dict(cli.DEFAULT_MODULES))
    msg = str(exc.value)
    for w in words:
        assert w in msg, msg
    return msg


def test_demo_still_valid():
    cli.validate(Case.from_text(DEMO, "demo.toml"), dict(cli.DEFAULT_MODULES))


@pytest.mark.parametrize(
    "old, new, key",
    [
        ("E0 = 2.15e10", "E0 = nan", "E0"),
        ("E0 = 2.15e10", "E0 = inf", "E0"),
        ("mu_f = 1.0e-3", "mu_f = inf", "mu_f"),
        ("mu_f = 1.0e-3", "mu_f = nan", "mu_f"),
        ("t_sim = 2.5e-3", "t_sim = nan", "t_sim"),
        ("t_sim = 2.5e-3", "t_sim = inf", "t_sim"),
        ("k_time = 400.0", "k_time = 1e300", "k_time"),
        ("mass_damping = 8.0e4", "mass_damping = 8e20", "mass_damping"),
        ("rise_time = 5.0e-4", "rise_time = -nan", "rise_time"),
        ("value = 1.0e6", "value = [1.0e6]", "value"),
        ("volume_fraction = 0.5", "volume_fraction = 1", "volume_fraction"),
        ("n_sync = 20", "n_sync = 9223372036854775807", "n_sync"),
        ("n_bins = 5", "n_bins = 9223372036854775807", "n_bins"),
        ("fractions = [0.1, 0.2, 0.3, 0.5, 1.0]", "fractions = [0.1, nan, 1.0]", "fractions"),
        ("seed = 1 ", "seed = 18446744073709551615 ", "seed"),
    ],
    ids=lambda v: v if isinstance(v, str) and "=" not in v else None,
)
def test_impossible_value_refused_naming_its_key(old, new, key):
    _refused(_edit(old, new), key)


@pytest.mark.parametrize(
    "old, new, key",
    [
        # a x 1e6 unit slip (ms or mm read as s or m) on keys that had only the +-1e15 limit
        ("mass_damping = 8.0e4", "mass_damping = 8.0e10", "mass_damping"),
        ("rise_time = 5.0e-4", "rise_time = 5.0e4", "rise_time"),
        ("k_time = 400.0", "k_time = 4.0e14", "k_time"),
    ],
    ids=["mass_damping", "rise_time", "k_time"],
)
def test_unit_slip_refused_naming_its_key(old, new, key):
    _refused(_edit(old, new), key, "plausible range")


def test_unit_slip_on_a_bc_displacement_refused():
    bc = DEMO + (
        '\n[[mech.bc]]\nset = "top"\ncomponents = ["uz"]\nkind = "displacement"\n'
        'value = 1.0e3\nhistory = "ramp"\nrise_time = 1.0e-3\n'
    )
    _refused(bc, "value", "plausible range")


@pytest.mark.parametrize("key", ["open", "io", "heartbeat", "step"])
def test_timeouts_have_an_upper_bound(key):
    text = DEMO + f"\n[coupling.timeouts]\n{key} = 1e12\n"
    with pytest.raises(CaseError, match=key):
        Schedule.from_case(Case.from_text(text))


def test_timeout_nan_does_not_disable_hang_detection():
    text = DEMO + "\n[coupling.timeouts]\nio = nan\n"
    with pytest.raises(CaseError, match="io"):
        Schedule.from_case(Case.from_text(text.replace("[coupling]\n", "[coupling]\n", 1)))


def test_nan_in_a_list_refused():
    text = _edit(
        'history = "ramp"                # raised linearly over the first 4 coupling steps\n'
        "rise_time = 5.0e-4",
        'history = "table"\ntimes = [0.0, nan]\nvalues = [0.0, 1.0]',
    )
    _refused(text, "times", "not a usable number")


def test_inf_in_a_list_refused():
    text = _edit(
        'history = "ramp"                # raised linearly over the first 4 coupling steps\n'
        "rise_time = 5.0e-4",
        'history = "table"\ntimes = [0.0, inf]\nvalues = [0.0, 1.0]',
    )
    _refused(text, "times[1]")


def test_typo_reported_under_the_typo_not_the_key_it_leaves_unread():
    # rise_time first: the first unknown key in file order was reported, not the typo
    text = _edit(
        'history = "ramp"                # raised linearly over the first 4 coupling steps\n'
        "rise_time = 5.0e-4",
        'rise_time = 5.0e-4\nhistroy = "ramp"',
    )
    msg = _refused(text, "histroy", "did you mean 'history'")
    assert "rise_time" not in msg.split("unknown key")[0]


def test_no_mesh_refused_before_start():
    start, end = DEMO.index("[mesh]"), DEMO.index("# ----", DEMO.index("[mesh.aggregates]"))
    _refused(DEMO[:start] + DEMO[end:], "missing section [mesh]")


def test_bad_utf8_is_a_case_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_bytes(DEMO.encode() + b"\n# \xff\xfe\n")
    with pytest.raises(CaseError, match="not UTF-8"):
        Case.load(p)


@pytest.mark.parametrize("depth", [17, 5000])
def test_deep_nesting_is_a_case_error(depth):
    with pytest.raises(CaseError, match="nested"):
        Case.from_text("a = " + "[" * depth + "]" * depth)


@pytest.mark.parametrize("value", ["[1.0e6, 2.0]", "{ a = 1 }", '"1e6"'])
def test_post_reads_a_load_that_is_not_a_number_as_case_error(value):
    case = Case.from_text(_edit("value = 1.0e6", f"value = {value}"), "demo.toml")
    with pytest.raises(CaseError, match=r"\[mech.load\[0\]\] value"):
        terzaghi.read_setup(case)


def test_flow_bc_value_not_a_number_in_post():
    case = Case.from_text(_edit("value = 0.0", "value = [0.0]"), "demo.toml")
    with pytest.raises(CaseError, match=r"\[flow.bc\[0\]\] value"):
        terzaghi.read_setup(case)


@pytest.mark.parametrize(
    "old, new",
    [
        ("size = [0.05, 0.05, 0.1]", "size = [50.0, 50.0, 100.0]"),  # mm for m
        ("size = [0.05, 0.05, 0.1]", "size = [100.0, 0.1, 0.1]"),  # a 100 m prism
    ],
)
def test_mesh_too_large_for_the_machine_refused_before_allocation(old, new):
    msg = _refused(_edit(old, new), "[mesh] size", "GB", "d_min")
    assert "the machine has" in msg


def test_memory_estimate_tracks_the_measured_node_counts():
    """209 / 1173 estimated for 223 / 1183 nodes built (demo, terzaghi_mode1)."""
    for name, built in (("demo", 223), ("terzaghi_mode1", 1183)):
        est = mesh_params.estimated_nodes(
            mesh_params.read_mesh_params(Case.load(REPO / "cases" / f"{name}.toml"))
        )
        assert abs(est - built) / built < 0.1, (name, est)


def test_memory_check_uses_the_machine(monkeypatch):
    monkeypatch.setattr(mesh_params, "machine_memory", lambda: 10**6)  # 1 MB
    _refused(DEMO, "0.001 GB")
