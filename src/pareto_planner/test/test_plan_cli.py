"""CLI ``plan``: JSON equal to the core's design; bad arguments exit non-zero, one line."""
import json
import subprocess
import sys

import numpy as np
from pareto_planner.collocation import DesignProblem, TrajectoryDesigner
import pytest


def _plan(*args):
    return subprocess.run([sys.executable, '-m', 'pareto_planner.plan_cli', *args],
                          capture_output=True, text=True, timeout=60)


def test_json_equals_the_core_design():
    out = _plan('--mu', '100', '--poles=-30,-300', '--estimator', 'eq30', '--knots', '40',
                '--json')
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert {'mu', 'J', 'E', 'status', 't', 'y', 'v', 'a', 'e', 'solver_path'} <= set(data)
    core = TrajectoryDesigner(DesignProblem(knots=40, lam=-30.0, estimator='eq30')).solve(100.0)
    assert data['mu'] == 100.0 and data['status'] == 'optimal'
    assert data['J'] == pytest.approx(core.J, rel=1e-12)
    assert data['E'] == pytest.approx(core.E, rel=1e-12)
    for key in 'tyvae':
        np.testing.assert_allclose(data[key], getattr(core, key), rtol=0, atol=1e-12)


def test_closed_loop_optimal_flag():
    out = _plan('--mu', '0', '--poles=-20,-200', '--closed-loop-optimal', '--json')
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data['kind'] == 'closed_loop_optimal' and len(data['y']) == 61


def test_help_explains_every_option():
    out = _plan('--help')
    assert out.returncode == 0
    for option in ('--mu', '--poles', '--estimator', '--knots', '--horizon', '--target',
                   '--closed-loop-optimal', '--json'):
        assert option in out.stdout


@pytest.mark.parametrize('args, word', [
    (['--mu', '-1', '--poles=-20,-200'], 'mu'),
    (['--mu', 'nan', '--poles=-20,-200'], 'mu'),
    (['--mu', '1', '--poles=-20,5'], 'negative'),
    (['--mu', '1', '--controller', 'pid:kp=2160'], "missing parameter 'ki'"),
    (['--mu', '1', '--controller', 'nolaw:x=1'], 'unknown law'),
    (['--mu', '1', '--horizon', '2000'], 'exceeds'),
    (['--mu', '1', '--poles=-20'], 'even number'),
    (['--mu', '1', '--poles=-20,-200', '--knots', '1'], 'knots'),
    (['--mu', '1', '--poles=-20,-200', '--horizon', '0'], 'horizon'),
    (['--mu', '1', '--poles=-20,-200', '--target', '9'], 'target'),
    (['--mu', '1', '--poles=-20,-200', '--estimator', 'eq99'], 'estimator'),
    (['--poles=-20,-200'], '--mu')])
def test_bad_arguments_exit_non_zero_with_one_line(args, word):
    out = _plan(*args, '--json')
    assert out.returncode != 0
    assert out.stdout == ''
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], out.stderr
