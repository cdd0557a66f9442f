"""The course controller under fuzzed measurements, and its recovery from one bad sample.

1. **Fuzz**: ``--steps`` (default 10⁶) steps of the compiled C controller (default gains) on a
   smooth random walk of a boat's measurements (heading, yaw rate, velocity, heel, piecewise
   constant references) in which ``--bad`` (default 2 %) of the samples get one to three fields
   replaced by an extreme value: NaN, ±inf, ±1e300, ±1e17, ±1e15, ±100, or a float of random
   bits (any magnitude). Counts non-finite outputs, rudder commands beyond ±δ_max, the status
   flags, the largest |ĉ|, and the samples the controller judged otherwise than an independent
   transcription of its plausibility limits; the first ``--parity`` steps are also run through
   the CasADi Function (Python) and compared with the C bit for bit.
2. **Recovery**: Fig. 7's switching controller (velocity noise 0.02 m/s, 4 m/s of wind) sails to
   a waypoint ``--distance`` m away; one bad sample of each kind at ``--fault-at`` s. Reported:
   the time from the fault until the rudder stays within 1° of the undisturbed run's, whether
   the waypoint was reached, the largest crosstrack, and the sailed time — with the
   measurement guard, and with the controller's limits and ĉ bound set to 1e308 (no guard).

Prints both tables, measured in this run.

Run: ``python benchmarks/bench_controller_fuzz.py [--steps 1000000] [--markdown docs/tables/controller_fuzz.md]``
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from report import emit_table

from sailopt.closed_loop import run_scenario
from sailopt.control import MEASUREMENT_NAMES, CompiledController, ControllerGains, ControlStatus, SymbolicController
from sailopt.control.symbolic import ANGLE_LIMIT, HEEL_LIMIT
from sailopt.sim.sensors import BAD_SAMPLES

EXTREMES = np.array([np.nan, np.inf, -np.inf, 1e300, -1e300, 1e17, -1e17, 1e15, -1e15, 100.0, -100.0])

NO_GUARD = {"max_speed": 1e308, "max_yaw_rate": 1e308, "max_accel": 1e308, "c_hat_max": 1e308}


def measurement_stream(n: int, bad_fraction: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(n, 7) measurements in MEASUREMENT_NAMES order, and the mask of the samples made bad."""
    dt = 0.1
    omega = np.clip(np.cumsum(rng.normal(0.0, 0.02, n)) * 0.1, -1.0, 1.0)
    psi = np.cumsum(omega) * dt
    speed = 1.5 + 0.5 * np.sin(np.arange(n) * dt / 30.0) + rng.normal(0.0, 0.02, n)
    drift = 0.1 * np.sin(np.arange(n) * dt / 50.0)
    course = psi + drift
    x = np.empty((n, len(MEASUREMENT_NAMES)))
    x[:, 0], x[:, 1] = psi, omega
    x[:, 2], x[:, 3] = speed * np.cos(course), speed * np.sin(course)
    x[:, 4] = 0.2 * np.sin(np.arange(n) * dt / 7.0)
    x[:, 5] = np.repeat(rng.uniform(-math.pi, math.pi, n // 600 + 1), 600)[:n]
    x[:, 6] = 0.0
    bad = rng.random(n) < bad_fraction
    for i in np.flatnonzero(bad):
        for j in rng.choice(len(MEASUREMENT_NAMES), size=rng.integers(1, 4), replace=False):
            if rng.random() < 0.5:
                x[i, j] = EXTREMES[rng.integers(EXTREMES.size)]
            else:
                x[i, j] = rng.integers(0, 2**64, dtype=np.uint64, endpoint=False).view(np.float64)
    return x, bad


def plausible(m: np.ndarray, state: np.ndarray, g: ControllerGains) -> bool:
    """Independent transcription of the guard (sailopt.control.symbolic, "Measurement guard")."""
    if not np.all(np.isfinite(m)):
        return False
    psi_raw, omega, vn, vw, phi, gamma_r, omega_r = m.tolist()
    psi = math.atan2(math.sin(psi_raw), math.cos(psi_raw))
    v_long, v_lat = vn * math.cos(psi) + vw * math.sin(psi), -vn * math.sin(psi) + vw * math.cos(psi)
    accel_ok = state[-1] < 0.5 or math.hypot(v_long - state[1], v_lat - state[2]) <= g.max_accel * g.dt
    return (abs(psi_raw) <= ANGLE_LIMIT and abs(gamma_r) <= ANGLE_LIMIT
            and abs(math.atan2(math.sin(phi), math.cos(phi))) <= HEEL_LIMIT
            and math.hypot(vn, vw) <= g.max_speed and abs(omega) <= g.max_yaw_rate
            and abs(omega_r) <= g.max_yaw_rate and accel_ok)


def fuzz(steps: int, bad_fraction: float, parity_steps: int, seed: int) -> str:
    g = ControllerGains()
    rng = np.random.default_rng(seed)
    x, bad = measurement_stream(steps, bad_fraction, rng)
    ctrl, twin = CompiledController(g), SymbolicController(g)
    flags = dict.fromkeys((f for f in ControlStatus if f.name and f != ControlStatus.OK), 0)
    non_finite = beyond = disagree = parity_diff = 0
    max_c_hat = 0.0
    t0 = time.perf_counter()
    for k in range(steps):
        m = x[k]
        expected = plausible(m, ctrl.state, g)
        delta_r, status, diag = ctrl.step(m.tolist())
        if k < parity_steps:
            d2, s2, diag2 = twin.step(m.tolist())
            parity_diff += (d2 != delta_r) or (s2 != status) or (diag2 != diag)
        values = [delta_r, *diag.values()]
        non_finite += not all(math.isfinite(v) for v in values)
        beyond += abs(delta_r) > g.delta_max
        disagree += bool(status & ControlStatus.INVALID_INPUT) == expected
        for flag in flags:
            flags[flag] += bool(status & flag)
        max_c_hat = max(max_c_hat, abs(ctrl.state[0]))
    seconds = time.perf_counter() - t0
    flag_text = ", ".join(f"{f.name} {n}" for f, n in flags.items() if n)
    return "\n".join([
        (f"Controller fuzz (`bench_controller_fuzz.py`): {steps} steps of the generated C, default gains, "
         f"{bad.sum()} samples made bad ({100 * bad_fraction:g} %), seed {seed}, {seconds:.0f} s:"),
        "",
        ("| non-finite outputs | \\|δ_r\\| > δ_max | judged unlike the reference limits | C ≠ Python (first "
         f"{parity_steps} steps) | largest \\|ĉ\\| (rad/s²) | flags |"),
        "|---|---|---|---|---|---|",
        f"| {non_finite} | {beyond} | {disagree} | {parity_diff} | {max_c_hat:.3g} | {flag_text} |",
        "",
    ])


def recovery_s(clean, faulty, fault_at_s: float) -> float:
    """Seconds after the fault to the last control period the rudders differ by more than 1° (inf: never)."""
    a, b = clean.dataset["log_delta_r"].values, faulty.dataset["log_delta_r"].values
    t = clean.dataset["control_time"].values
    n = min(a.size, b.size)
    off = np.flatnonzero(np.abs(a[:n] - b[:n]) > math.radians(1.0))
    if off.size and off[-1] == n - 1:
        return math.inf
    return 0.0 if off.size == 0 else float(t[off[-1]] - fault_at_s)


def recovery(distance_m: float, fault_at_s: float) -> str:
    rows = []
    for label, overrides in (("guard", {}), ("no guard", NO_GUARD)):
        gains = ControllerGains(**overrides)
        clean = run_scenario("fig7", "switching", distance_m=distance_m, gains=gains).runs["switching"]
        rows.append(f"| {label} | none | – | {'yes' if clean.reached else 'no'} | {clean.max_crosstrack_m:.1f} | "
                    f"{clean.duration_s:.0f} |")
        for kind, fault in BAD_SAMPLES.items():
            run = run_scenario("fig7", "switching", distance_m=distance_m, gains=gains,
                               sensor_faults={fault_at_s: fault}).runs["switching"]
            back = recovery_s(clean, run, fault_at_s)
            rows.append(f"| {label} | {kind} | {'never' if math.isinf(back) else f'{back:.1f}'} | "
                        f"{'yes' if run.reached else 'no'} | {run.max_crosstrack_m:.1f} | {run.duration_s:.0f} |")
    return "\n".join([
        (f"One bad sample at t = {fault_at_s:g} s, Fig. 7 switching controller, waypoint {distance_m:g} m away "
         "(`bench_controller_fuzz.py`; no guard = limits and ĉ bound at 1e308, |ψ| ≤ 1e6 rad still checked):"),
        "",
        "| controller | bad sample | rudder back within 1° after (s) | reached | max crosstrack (m) | sailed (s) |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
    ])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--bad", type=float, default=0.02, help="fraction of samples made bad")
    parser.add_argument("--parity", type=int, default=20_000, help="steps also run through the CasADi Function")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--distance", type=float, default=2000.0, help="waypoint distance of the recovery runs, m")
    parser.add_argument("--fault-at", type=float, default=60.0, help="time of the bad sample, s")
    parser.add_argument("--markdown", type=Path, help="also write the tables to this file")
    args = parser.parse_args()
    text = fuzz(args.steps, args.bad, args.parity, args.seed) + "\n" + recovery(args.distance, args.fault_at)
    emit_table(text, args.markdown)


if __name__ == "__main__":
    main()
