"""Lint of the pareto_planner package: flake8/pep257-style rules through ruff."""
import pathlib
import subprocess
import sys

PACKAGE_ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_ruff_clean():
    """The package passes ruff with the workspace rules (E, W, F, D, I)."""
    result = subprocess.run(
        [sys.executable, '-m', 'ruff', 'check', '--no-cache', str(PACKAGE_ROOT)],
        capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
