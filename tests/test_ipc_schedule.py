"""[coupling] reading (ipc.schedule): sync times, output merge, refusals.

Times are compared exactly where they are computed from the same numbers
(linspace), and to 1e-12 relative where the merge tolerance applies.
"""

import numpy as np
import pytest

from ipc.schedule import Schedule
from mldpm_case import Case, CaseError


def sched(text):
    return Schedule.from_case(Case.from_text(text, "test.toml"))


def test_defaults_and_n_sync():
    s = sched("[coupling]\nt_sim = 2.0\nn_sync = 4\n")
    np.testing.assert_array_equal(s.sync_times, [0, 0.5, 1, 1.5, 2])
    assert s.k_time == 1.0 and s.scheme == "jacobi" and s.n_steps == 4
    assert [s.is_output(k) for k in range(5)] == [False] * 4 + [True]


def test_output_times_are_merged_into_sync_times():
    s = sched(
        "[coupling]\nt_sim = 1.0\nn_sync = 2\noutput_times = [0.0, 0.25, 1.0]\n"
        "k_time = 1e3\nscheme = 'gauss-seidel'\n"
    )
    np.testing.assert_array_equal(s.sync_times, [0, 0.25, 0.5, 1.0])
    assert [s.is_output(k) for k in range(4)] == [True, True, False, True]
    assert s.flow_time(0.5) == 500.0 and s.scheme == "gauss-seidel"


def test_near_duplicate_times_merge():
    s = sched(
        "[coupling]\nt_sim = 1.0\nsync_times = [0.5, 1.0]\noutput_times = [0.5000000000001]\n"
    )
    assert s.n_steps == 2 and s.is_output(1)


def test_explicit_sync_times_and_n_output():
    s = sched("[coupling]\nt_sim = 3.0\nsync_times = [1.0, 2.5]\nn_output = 3\n")
    np.testing.assert_array_equal(s.sync_times, [0, 1, 2, 2.5, 3])
    assert [s.is_output(k) for k in range(5)] == [False, True, True, False, True]


def test_timeouts():
    s = sched("[coupling]\nt_sim = 1.0\n[coupling.timeouts]\nopen = 5\nio = 3\nheartbeat = 0.5\n")
    assert (s.timeouts.open, s.timeouts.io, s.timeouts.heartbeat) == (5, 3, 0.5)


@pytest.mark.parametrize(
    "text, match",
    [
        ("[coupling]\n", r"\[coupling\] t_sim: missing"),
        ("[coupling]\nt_sim = -1.0\n", r"t_sim: must be > 0"),
        (
            "[coupling]\nt_sim = 1.0\nn_sync = 2\nsync_times = [0.5]\n",
            "either n_sync or sync_times",
        ),
        ("[coupling]\nt_sim = 1.0\nsync_times = [0.5, 0.2]\n", "increase strictly"),
        ("[coupling]\nt_sim = 1.0\nsync_times = [2.0]\n", r"lie in \[0, t_sim"),
        ("[coupling]\nt_sim = 1.0\nscheme = 'seidel'\n", "must be one of 'jacobi', 'gauss-seidel'"),
        ("[coupling]\nt_sim = 1.0\nn_synk = 3\n", "unknown key; did you mean 'n_sync'"),
        ("[coupling]\nt_sim = 1.0\n[coupling.timeouts]\nio = 1\nheartbeat = 1\n", "at most io/3"),
        ("[coupling]\nt_sim = 1.0\nk_time = 0\n", "k_time: must be > 0"),
    ],
)
def test_refusals_name_the_key(text, match):
    with pytest.raises(CaseError, match=match) as ei:
        sched(text)
    assert "test.toml" in str(ei.value)
