"""Single-threaded BLAS in every entry point, set once (``fracmon_ros.blas``) before numpy loads."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def import_order(code: str) -> tuple[list[str], str]:
    """Modules in the order ``python -X importtime`` reports them finishing, and stdout."""
    env = {k: v for k, v in os.environ.items() if k not in VARIABLES}
    out = subprocess.run([sys.executable, "-X", "importtime", "-c", code], env=env,
                         capture_output=True, text=True, check=True, cwd=ROOT)
    names = [line.rsplit("|", 1)[-1].strip() for line in out.stderr.splitlines()
             if line.startswith("import time:") and "|" in line]
    return names, out.stdout


@pytest.mark.parametrize("module", ["fracmon_ros.cli", "fracmon_ros.nodes"])
def test_entry_point_sets_one_thread_before_numpy(module):
    code = (f"import {module}, os\nimport fracmon_ros.commands.analysis.identify\n"
            "print(','.join(os.environ[v] for v in "
            f"{VARIABLES!r}))")
    names, stdout = import_order(code)
    assert stdout.strip() == "1,1,1"
    assert "fracmon_ros.blas" in names and "numpy" in names
    assert names.index("fracmon_ros.blas") < names.index("numpy")


def test_a_setting_of_the_caller_is_kept():
    env = dict(os.environ, OPENBLAS_NUM_THREADS="2")
    out = subprocess.run([sys.executable, "-c", "import fracmon_ros.cli, os; "
                          "print(os.environ['OPENBLAS_NUM_THREADS'])"], env=env,
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "2"


@pytest.mark.parametrize("script", sorted((ROOT / "benchmarks").glob("bench_*.py")),
                         ids=lambda p: p.name)
def test_every_benchmark_imports_blas_first(script):
    tree = ast.parse(script.read_text(encoding="utf-8"))
    imports = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))
               and not (isinstance(n, ast.ImportFrom) and n.module == "__future__")]
    first = imports[0]
    assert isinstance(first, ast.Import) and first.names[0].name == "fracmon_ros.blas", \
        f"{script.name}: first import is not fracmon_ros.blas"
