"""A toy poroelastic pair implementing :class:`ipc.contract.CoupledSolver`.

Physics (one scalar per tet, all tets alike, so the answer is an ODE):

* mech: volumetric strain ``e = e_load(t) + b p / K`` (quasi-static: a load
  ramp ``e_load = rate * t`` plus the Biot expansion of the held pressure);
  crack opening ``w = crack_gain * e`` on every facet.
* flow: ``dp/dt_f = -(p - p_bc)/tau - (b / S) de/dt_f`` integrated by backward
  Euler with ``nsub`` substeps per coupling step, ramping ``e`` linearly from the
  previous received value to the latest (the contract's subcycling rule).

With ``b = 0`` the two are one-way (p relaxes to p_bc independent of e).
The ``[fake]`` table also holds fault knobs; see ``validate_case``.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np

from ipc.progress import Progress
from ipc.schedule import Schedule
from mldpm_case import register_section

KNOBS = {
    "n_tets": 10,
    "n_facets": 120,
    "n_particles": 20,
    "n_flow_elements": 15,
    "b": 0.5,
    "K": 1.0,
    "S": 1.0,
    "tau": 1.0,
    "p_bc": 1.0,
    "rate": 0.1,
    "crack_gain": 1e-3,
    "nsub": 20,
    "step_sleep": 0.0,
    "die_at_step": -1,
    "die_role": "",
    "hang_at_step": -1,
    "hang_role": "",
    "fingerprint": "fake-mesh-1",
    "fingerprint_flow": "",
    "n_tets_flow": -1,
    "init_sleep": 0.0,
    "init_sleep_role": "",
    "crash_at_step": -1,
    "crash_role": "",
    "time_offset_flow": 0.0,
}


def validate_case(case):
    sec = case.section("fake", required=False)
    out = {}
    for k, v in KNOBS.items():
        if isinstance(v, bool):
            out[k] = sec.get_bool(k, v)
        elif isinstance(v, int):
            out[k] = sec.get_int(k, v)
        elif isinstance(v, float):
            out[k] = sec.get_float(k, v)
        else:
            out[k] = sec.get_str(k, v)
    sec.reject_unknown()
    Schedule.from_case(case)
    return out


def _read_section(case, sections):
    return validate_case(case)


# the orchestrator imports a launch module it is given (--mech-module), so [fake] is
# validated with the other sections before anything starts
register_section("fake", _read_section)


class FakeSolver:
    def __init__(self, role, case, out_dir=None):
        self.role = role
        self.case = case
        self.k = validate_case(case)
        self.schedule = Schedule.from_case(case)
        self.out_dir = Path(out_dir) if out_dir else None
        n = self.k["n_tets"]
        if role == "flow" and self.k["n_tets_flow"] >= 0:
            n = self.k["n_tets_flow"]
        self.n_tets = n
        self.t = 0.0
        self.step = 0
        self.p = np.zeros(n)
        self.e = np.zeros(n)
        self.e_prev = np.zeros(n)
        self.e_in = np.zeros(n)
        self.p_in = np.zeros(n)
        self.pa_prev = np.zeros(n)  # pressures the mech applied (fixed-stress lag)
        self.pa_in = np.zeros(n)
        self.beta = 0.0  # fixed-stress b^2/K_dr, 0 = off
        self.hold_next_window_pressure = False
        self.history = []
        self.progress = Progress(role, t_end=self.schedule.t_sim)

    def _knob_for(self, name):
        at = self.k[f"{name}_at_step"]
        who = self.k[f"{name}_role"]
        return at >= 0 and (who in ("", self.role)) and self.step == at

    def initialize(self):
        if self.k["init_sleep"] > 0 and self.k["init_sleep_role"] in ("", self.role):
            time.sleep(self.k["init_sleep"])
        fp = self.k["fingerprint"]
        if self.role == "flow" and self.k["fingerprint_flow"]:
            fp = self.k["fingerprint_flow"]
        if self.out_dir:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            self.result = open(self.out_dir / f"{self.role}.jsonl", "w")
        else:
            self.result = None
        self._update_mech()
        return {
            "role": self.role,
            "mesh_fingerprint": fp,
            "counts": {
                "particles": self.k["n_particles"],
                "tets": self.n_tets,
                "facets": self.k["n_facets"],
                "flow_elements": self.k["n_flow_elements"],
            },
            "biot_coefficient": self.k["b"],
            "drained_bulk_modulus": self.k["K"],
        }

    _STATE = ("p", "e", "e_prev", "e_in", "p_in", "pa_prev", "pa_in")

    def save_state(self):
        st = {k: getattr(self, k).copy() for k in self._STATE}
        st["t_step"] = np.array([self.t, self.step])
        return st

    def load_state(self, st):
        for k in self._STATE:
            setattr(self, k, st[k].copy())
        self.t, self.step = float(st["t_step"][0]), int(st["t_step"][1])

    def set_fixed_stress(self, beta):
        self.beta = beta

    def _update_mech(self):
        k = self.k
        self.e = k["rate"] * self.t + k["b"] * self.p_in / k["K"]

    def fields_out(self):
        if self.role == "mech":
            w = np.full(self.k["n_facets"], self.k["crack_gain"] * float(self.e.mean()))
            return {
                "crack_opening_normal": w,
                "volumetric_strain": self.e.copy(),
                "pressure_applied": self.p_in.copy(),
            }
        return {"pressure": self.p.copy()}

    def fields_in(self, fields):
        if self.role == "mech":
            self.p_in = fields["pressure"].copy()
        else:
            self.e_prev = self.e_in
            self.e_in = fields["volumetric_strain"].copy()
            self.pa_prev = self.pa_in
            self.pa_in = fields["pressure_applied"].copy()

    def advance_to(self, t_mech):
        self.step += 1
        if self._knob_for("die"):
            os.kill(os.getpid(), signal.SIGKILL)
        if self._knob_for("crash"):
            raise RuntimeError(f"fake {self.role} crashed on purpose at step {self.step}")
        if self._knob_for("hang"):
            signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGTERM, signal.SIGINT])
            while True:
                time.sleep(1)
        k = self.k
        t0 = self.t
        if k["step_sleep"] > 0:
            end = time.monotonic() + k["step_sleep"]
            while time.monotonic() < end:
                time.sleep(0.01)
                self.progress.update(step=self.step, t=t0)
        if self.role == "mech":
            self.t = t_mech
            self._update_mech()
        else:
            kt = self.schedule.k_time
            nsub = k["nsub"]
            dtf = kt * (t_mech - t0) / nsub
            de = (self.e_in - self.e_prev) / nsub  # ramp e_prev -> e_in
            dpa = (self.pa_in - self.pa_prev) / nsub
            fs = self.beta / k["S"]
            for _ in range(nsub):
                # backward Euler of dp/dt = -(p - p_bc)/tau - (b/S) de/dt, with the
                # fixed-stress storage (beta/S)(dp - dp_applied) when beta > 0
                self.p = (
                    (1.0 + fs) * self.p
                    + dtf / k["tau"] * k["p_bc"]
                    - k["b"] / k["S"] * de
                    + fs * dpa
                ) / (1.0 + fs + dtf / k["tau"])
                self.progress.update(step=self.step, t=self.t)
            self.t = t_mech + k["time_offset_flow"]

    def write_output(self):
        rec = {
            "t": self.t,
            "p_mean": float((self.p if self.role == "flow" else self.p_in).mean()),
            "e_mean": float((self.e if self.role == "mech" else self.e_in).mean()),
        }
        self.history.append(rec)
        if self.result:
            self.result.write(json.dumps(rec) + "\n")
            self.result.flush()

    def finalize(self):
        if self.result:
            self.result.close()
            self.result = None
        return {"steps": self.step, "t": self.t}


def main(role, argv=None):
    import argparse

    from ipc.runner import main_guard, run_coupled, run_standalone
    from mldpm_case import Case

    ap = argparse.ArgumentParser(prog=f"fake-{role}")
    ap.add_argument("case")
    ap.add_argument("--mesh")
    ap.add_argument("--out")
    ap.add_argument("--coupled")
    a = ap.parse_args(argv)

    def body():
        case = Case.load(a.case)
        solver = FakeSolver(role, case, a.out)
        sched = solver.schedule
        if a.coupled:
            run_coupled(solver, sched, Path(a.coupled), role)
        else:
            run_standalone(solver, sched)

    sys.exit(main_guard(body))
