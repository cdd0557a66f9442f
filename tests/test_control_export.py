"""The exported C folder: strict build without CasADi, demo == CompiledController; gains files."""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sailopt.control import (
    CSV_INPUT_COLUMNS,
    CSV_LOG_COLUMNS,
    DEMO_OUTPUT_COLUMNS,
    DIAGNOSTIC_NAMES,
    GAIN_NAMES,
    MEASUREMENT_NAMES,
    CompiledController,
    ControllerConfigError,
    ControllerGains,
    export_controller,
    write_control_log,
)

CLEAN_ENV = {"PATH": "/usr/bin:/bin", "LC_ALL": "C"}  # no venv, no CasADi


def build_export(out: Path, gains=None) -> Path:
    export_controller(out, gains)
    proc = subprocess.run(
        ["make", "-C", str(out), "EXTRA_CFLAGS=-Werror"],
        capture_output=True,
        text=True,
        env=CLEAN_ENV,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "warning" not in (proc.stdout + proc.stderr).lower()
    return out / "controller_demo"


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_export(tmp_path_factory.mktemp("export"))


def run_demo(demo: Path, text: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(demo)], input=text, capture_output=True, text=True, env=CLEAN_ENV, check=False)


def random_rows(n: int, seed: int) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(n):
        row = {"t": 0.1 * k}
        row |= {name: float(rng.uniform(-3, 3)) for name in MEASUREMENT_NAMES}
        row["delta_r"] = float(rng.uniform(-0.5, 0.5))
        rows.append(row)
    rows[7]["v_north"] = rows[7]["v_west"] = 0.0  # a standstill
    rows[11]["psi"] = math.nan  # a sensor glitch
    return rows


def parse_output(text: str) -> list[dict[str, float]]:
    reader = csv.DictReader(io.StringIO(text))
    assert tuple(reader.fieldnames) == DEMO_OUTPUT_COLUMNS
    return [{k: float(v) for k, v in row.items()} for row in reader]


def assert_reproduces(out_rows, in_rows, ctrl: CompiledController) -> None:
    assert len(out_rows) == len(in_rows)
    for got, row in zip(out_rows, in_rows):
        delta_r, status, diag = ctrl.step(row)
        assert int(got["status"]) == int(status)
        assert got["delta_r"] == pytest.approx(delta_r, rel=1e-12, abs=1e-12)
        for name in DIAGNOSTIC_NAMES:
            assert got[name] == pytest.approx(diag[name], rel=1e-12, abs=1e-12), name


def test_export_contains_everything(tmp_path):
    written = export_controller(tmp_path)
    names = {p.name for p in written}
    assert names == {
        "sailopt_ctrl.c",
        "sailopt_ctrl.h",
        "sailopt_controller.h",
        "sailopt_controller.c",
        "sailopt_gains.h",
        "controller_demo.c",
        "Makefile",
    }
    assert all((tmp_path / n).is_file() for n in names)
    assert "-std=c99 -Wall -Wextra -O2" in (tmp_path / "Makefile").read_text()


def test_demo_reproduces_compiled_controller(demo, library, tmp_path):
    rows = random_rows(60, seed=1)
    log = write_control_log(tmp_path / "log.csv", rows)
    proc = run_demo(demo, log.read_text())
    assert proc.returncode == 0, proc.stderr
    out = parse_output(proc.stdout)
    assert out[11]["status"] == 1 and out[11]["delta_r"] == 0.0
    assert_reproduces(out, rows, CompiledController(library=library))


def test_demo_ignores_extra_columns_in_any_order(demo, library):
    rows = random_rows(25, seed=2)
    columns = ["junk", *reversed(CSV_LOG_COLUMNS), "more"]
    lines = [",".join(columns)]
    for row in rows:
        lines.append(",".join(["x"] + [repr(row[c]) for c in reversed(CSV_LOG_COLUMNS)] + ["7"]))
    proc = run_demo(demo, "\r\n".join(lines) + "\r\n\n")
    assert proc.returncode == 0, proc.stderr
    assert_reproduces(parse_output(proc.stdout), rows, CompiledController(library=library))


def test_demo_rejects_missing_columns(demo):
    header = [c for c in CSV_INPUT_COLUMNS if c not in ("omega", "phi")]
    proc = run_demo(demo, ",".join(header) + "\n" + ",".join("0" * len(header)) + "\n")
    assert proc.returncode == 2
    assert "omega" in proc.stderr and "phi" in proc.stderr
    assert proc.stdout == ""
    assert run_demo(demo, "").returncode == 2


def test_demo_turns_bad_cells_into_flagged_safe_output(demo):
    header = ",".join(MEASUREMENT_NAMES)
    proc = run_demo(demo, f"{header}\n0.1,abc,1,0,0,0,0\n0.1,,1,0,0,0,0\n0.1,0,1\n")
    assert proc.returncode == 0, proc.stderr
    out = parse_output(proc.stdout)
    assert [r["status"] for r in out] == [1, 1, 1]
    assert all(r["delta_r"] == 0.0 for r in out)


def test_gains_file_is_compiled_in(tmp_path, library):
    gains = ControllerGains(v_crit=math.inf, k_p=0.7, k_i_omega=0.9, dt=0.05, anti_windup=False)
    gains_file = gains.to_file(tmp_path / "gains.toml")
    demo = build_export(tmp_path / "export", gains_file)
    assert "INFINITY" in (tmp_path / "export" / "sailopt_gains.h").read_text()
    rows = random_rows(20, seed=3)
    proc = run_demo(demo, write_control_log(tmp_path / "log.csv", rows).read_text())
    assert proc.returncode == 0, proc.stderr
    assert_reproduces(parse_output(proc.stdout), rows, CompiledController(gains, library=library))


def test_write_control_log(tmp_path):
    rows = [{c: float(i) for c in CSV_LOG_COLUMNS} | {"c_true": 0.5} for i in range(3)]
    path = write_control_log(tmp_path / "a.csv", rows, extra_columns=["c_true"])
    with path.open() as fh:
        read = list(csv.DictReader(fh))
    assert list(read[0]) == [*CSV_LOG_COLUMNS, "c_true"]
    assert float(read[2]["psi"]) == 2.0 and float(read[1]["c_true"]) == 0.5
    bad = [{c: 0.0 for c in CSV_LOG_COLUMNS if c != "gamma_r"}]
    with pytest.raises(KeyError, match="gamma_r"):
        write_control_log(tmp_path / "b.csv", bad)
    with pytest.raises(ValueError, match="duplicate"):
        write_control_log(tmp_path / "c.csv", rows, extra_columns=["psi"])


def test_export_needs_no_casadi_at_build_time(tmp_path):
    export_controller(tmp_path / "e")
    moved = tmp_path / "elsewhere"
    shutil.copytree(tmp_path / "e", moved)
    proc = subprocess.run(
        ["make", "-C", str(moved), "EXTRA_CFLAGS=-Werror"],
        capture_output=True,
        text=True,
        env=CLEAN_ENV,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    for f in moved.glob("*.[ch]"):
        assert "casadi/" not in f.read_text()


# --------------------------------------------------------------------------- gains


@pytest.mark.parametrize("suffix", [".toml", ".json"])
@pytest.mark.parametrize("v_crit", [0.5, math.inf, -1e3])
def test_gains_round_trip(tmp_path, suffix, v_crit):
    gains = ControllerGains(v_crit=v_crit, k_d=2.5, anti_windup=False)
    assert ControllerGains.from_file(gains.to_file(tmp_path / f"g{suffix}")) == gains


def test_gains_file_partial_and_unknown_keys(tmp_path):
    (tmp_path / "p.toml").write_text("k_p = 2\nv_crit = inf\n")
    g = ControllerGains.from_file(tmp_path / "p.toml")
    assert g.k_p == 2.0 and g.v_crit == math.inf and g.k_d == ControllerGains().k_d
    (tmp_path / "u.json").write_text(json.dumps({"k_p": 1.0, "kp_typo": 3.0}))
    with pytest.raises(ControllerConfigError, match="kp_typo"):
        ControllerGains.from_file(tmp_path / "u.json")
    (tmp_path / "bad.toml").write_text("k_p = [")
    with pytest.raises(ControllerConfigError, match="bad.toml"):
        ControllerGains.from_file(tmp_path / "bad.toml")
    (tmp_path / "neg.toml").write_text("k_d = -1.0\n")
    with pytest.raises(ControllerConfigError, match="k_d"):
        ControllerGains.from_file(tmp_path / "neg.toml")
    with pytest.raises(ControllerConfigError, match="suffix"):
        ControllerGains.from_file(tmp_path / "g.yaml")
    with pytest.raises(ControllerConfigError, match="cannot read"):
        ControllerGains.from_file(tmp_path / "missing.toml")
    with pytest.raises(ControllerConfigError, match="kp_typo"):
        export_controller(tmp_path / "x", tmp_path / "u.json")
    # With a base, absent keys keep the base's values instead of the defaults.
    base = ControllerGains(k_d=2.5, tau_blend=5.0)
    g = ControllerGains.from_file(tmp_path / "p.toml", base=base)
    assert g.k_p == 2.0 and g.v_crit == math.inf and g.k_d == 2.5 and g.tau_blend == 5.0


@pytest.mark.parametrize(
    "field, value",
    [
        ("k_p", 0.0),
        ("k_d", math.nan),
        ("eps", 2.0),
        ("delta_max", 2.0),
        ("v_crit", -math.inf),
        ("dt", math.inf),
        ("anti_windup", 1),
        ("j33", "33"),
        ("v_min", 1.5),
        ("lam", True),
        ("tau_blend", -0.1),
        ("tau_blend", math.inf),
    ],
)
def test_gains_validation(field, value):
    with pytest.raises(ControllerConfigError, match=field):
        ControllerGains(**{field: value})
    assert isinstance(ControllerConfigError("x"), ValueError)


def test_tau_blend_defaults_to_the_lagged_blend_and_zero_is_allowed():
    assert ControllerGains().tau_blend == 5.0  # the closed loop's lagged blend by default
    assert ControllerGains(tau_blend=0.0).tau_blend == 0.0


def test_gain_names_match_fields():
    assert GAIN_NAMES[0] == "k_omega_d" and len(GAIN_NAMES) == len(ControllerGains().to_vector())
