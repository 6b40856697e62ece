"""The simulation loops are cached on disk and stamped with the whole package's sources.

The loops compose kernels of several files (the laws, the supervisor, the inner loop), which
numba's own stamp (the defining file alone) would not see change; uncached, they were compiled
in every process (~4 s of each `polishplan run`).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from force_control import _jit

numba = pytest.importorskip("numba")

SCRIPT = textwrap.dedent(
    """
    import numpy as np
    from force_control import ControllerConfig, simulate_signals
    from force_control.nonlinear_plant import NonlinearPlantParams
    n = 200
    for plant in (None, NonlinearPlantParams()):
        trace = simulate_signals(
            ControllerConfig(), np.full(n, 10.0), np.full(n, 5000.0), np.full(n, 0.002),
            plant=plant,
        )
    """
)


def test_the_loops_use_the_package_stamp() -> None:
    from force_control._control_law import run_linear_loop
    from force_control.nonlinear_plant import run_nonlinear_loop

    for kernel in (run_linear_loop, run_nonlinear_loop):
        locator = kernel._cache._impl.locator
        assert isinstance(locator, _jit._PackageStamp)
        assert locator.get_source_stamp() == ("force_control", _jit.package_source_digest())


def test_a_new_process_loads_the_loops_from_the_cache() -> None:
    env = {**os.environ, "NUMBA_DEBUG_CACHE": "1"}
    for _ in range(2):  # the first may compile (a cold cache); the second must load
        run = subprocess.run(
            [sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, check=True
        )
    lines = (run.stdout + run.stderr).splitlines()
    for name in ("run_linear_loop", "run_nonlinear_loop"):
        mine = [line for line in lines if f"_{name}-" in line or f".{name}-" in line]
        assert any(line.startswith("[cache] data loaded from") for line in mine), mine
        assert not any(line.startswith("[cache] data saved") for line in mine), mine


def test_the_digest_covers_every_source_file_of_the_package(tmp_path, monkeypatch) -> None:
    for name in ("a.py", "b.py"):
        (tmp_path / name).write_text("x = 1\n")
    monkeypatch.setattr(_jit, "PACKAGE_DIR", tmp_path)
    digests = []
    for text in ("x = 1\n", "x = 2\n"):
        (tmp_path / "b.py").write_text(text)
        _jit.package_source_digest.cache_clear()
        digests.append(_jit.package_source_digest())
    _jit.package_source_digest.cache_clear()
    assert digests[0] != digests[1]
