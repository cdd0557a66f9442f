"""Generated C versus the CasADi Function, and the compile cache."""

from __future__ import annotations

import math
import re
import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sailopt.control import (
    DIAGNOSTIC_NAMES,
    MEASUREMENT_NAMES,
    STATE_NAMES,
    CompiledController,
    ControllerGains,
    ControlStatus,
    SymbolicController,
)
from sailopt.control.codegen import (
    LIBRARY_NAME,
    build_shared_library,
    cache_dir,
    generate_sources,
)
from sailopt.errors import CodegenError

finite = st.floats(-4.0, 4.0)
measurement_strategy = st.fixed_dictionaries({n: finite for n in MEASUREMENT_NAMES})
special = st.sampled_from([0.0, math.nan, math.inf, -math.inf, 1e-300, 1e300, -1e15, 1e17, 100.0, 3.5])
state_strategy = st.tuples(
    st.lists(st.floats(-2.0, 2.0), min_size=5, max_size=5), st.floats(0.0, 1.0), st.sampled_from([0.0, 1.0])
).map(lambda s: [*s[0], s[1], s[2]])
gains_strategy = st.builds(
    ControllerGains,
    k_omega_d=st.floats(0.1, 3.0),
    k_p=st.floats(0.1, 3.0),
    k_d=st.floats(0.1, 3.0),
    k_i_omega=st.floats(0.05, 2.0),
    lam=st.floats(1.0, 20.0),
    v_crit=st.sampled_from([0.5, 1.3, -1e3, math.inf]),
    eps=st.floats(0.05, 0.5),
    dt=st.floats(0.01, 0.2),
    tau_blend=st.sampled_from([0.0, 0.5, 5.0]),
    anti_windup=st.booleans(),
)


def assert_same(a, b, tol=1e-12):
    (da, sa, diag_a), (db, sb, diag_b) = a, b
    assert sa == sb
    assert da == pytest.approx(db, rel=tol, abs=tol)
    for name in DIAGNOSTIC_NAMES:
        assert diag_a[name] == pytest.approx(diag_b[name], rel=tol, abs=tol), name


@settings(max_examples=80, deadline=None)
@given(m=measurement_strategy, state=state_strategy, g=gains_strategy)
def test_c_matches_symbolic_on_random_inputs(library, m, state, g):
    c, s = CompiledController(g, library=library), SymbolicController(g)
    c.state = s.state = state
    assert_same(c.step(m), s.step(m))
    np.testing.assert_allclose(c.state, s.state, rtol=1e-12, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(m=measurement_strategy, name=st.sampled_from(MEASUREMENT_NAMES), bad=special)
def test_c_matches_symbolic_on_special_values(library, m, name, bad):
    c, s = CompiledController(library=library), SymbolicController()
    m = m | {name: bad}
    assert_same(c.step(m), s.step(m))
    np.testing.assert_array_equal(c.state, s.state)


@settings(max_examples=15, deadline=None)
@given(
    steps=st.lists(measurement_strategy, min_size=5, max_size=40),
    g=gains_strategy,
)
def test_c_matches_symbolic_over_a_sequence(library, steps, g):
    c, s = CompiledController(g, library=library), SymbolicController(g)
    for m in steps:
        assert_same(c.step(m), s.step(m))
        np.testing.assert_allclose(c.state, s.state, rtol=1e-12, atol=1e-12)
    c.reset()
    s.reset()
    np.testing.assert_array_equal(c.state, np.zeros(len(STATE_NAMES)))
    assert_same(c.step(steps[0]), s.step(steps[0]))


def test_step_accepts_sequences_and_rejects_bad_measurements(library):
    c = CompiledController(library=library)
    m = {"psi": 0.1, "omega": 0.0, "v_north": 1.0, "v_west": 0.0, "phi": 0.0, "gamma_r": 0.2, "omega_r": 0.0}
    by_name = c.step(m | {"t": 3.0})  # extra keys are ignored
    c.reset()
    assert c.step([m[n] for n in MEASUREMENT_NAMES]) == by_name
    with pytest.raises(KeyError, match="omega_r"):
        c.step({k: v for k, v in m.items() if k != "omega_r"})
    with pytest.raises(ValueError, match="7 values"):
        c.step([0.0, 1.0])
    assert isinstance(by_name[1], ControlStatus)


def test_generated_code_is_standalone_and_prefixed(tmp_path, library):
    files = generate_sources(tmp_path)
    includes = set()
    for f in files:
        includes |= set(re.findall(r"#include\s*[<\"]([^>\"]+)[>\"]", f.read_text()))
    assert includes <= {"math.h", "stddef.h", "sailopt_ctrl.h", "sailopt_controller.h"}
    nm = subprocess.run(["nm", "-D", "--defined-only", library], capture_output=True, text=True, check=False)
    if nm.returncode != 0:
        pytest.skip("nm not available")
    symbols = [line.split()[-1] for line in nm.stdout.splitlines() if line.strip()]
    exported = [s for s in symbols if not s.startswith("_")]
    assert exported and all(s.startswith("sailopt_") for s in exported), exported


def test_cache_is_reused_and_honours_env(tmp_path, monkeypatch):
    monkeypatch.setenv("SAILOPT_CACHE_DIR", str(tmp_path / "c"))
    assert cache_dir() == tmp_path / "c"
    first = build_shared_library()
    mtime = first.stat().st_mtime_ns
    second = build_shared_library()
    assert first == second and second.stat().st_mtime_ns == mtime
    assert first.name == LIBRARY_NAME and first.parent.parent == tmp_path / "c"
    # no temporary build directories are left behind
    assert [p.name for p in (tmp_path / "c").iterdir()] == [first.parent.name]
    monkeypatch.delenv("SAILOPT_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "sailopt"


def test_compiler_failure_raises_codegen_error_with_stderr(tmp_path, monkeypatch):
    monkeypatch.setenv("SAILOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "sh -c 'echo compiler-exploded >&2; exit 3'")
    with pytest.raises(CodegenError, match="compiler-exploded"):
        build_shared_library()
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    with pytest.raises(CodegenError, match="cannot run"):
        build_shared_library()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith("controller-")]


def test_cc_env_is_used(tmp_path, monkeypatch):
    log = tmp_path / "cc.log"
    wrapper = tmp_path / "mycc"
    wrapper.write_text(f'#!/bin/sh\necho "$@" >> {log}\nexec cc "$@"\n')
    wrapper.chmod(0o755)
    monkeypatch.setenv("SAILOPT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(wrapper))
    lib = build_shared_library()
    assert lib.is_file() and "-shared" in log.read_text()
    _, status, _ = CompiledController(library=lib).step([0.0] * 7)
    assert status & ControlStatus.LOW_SPEED
