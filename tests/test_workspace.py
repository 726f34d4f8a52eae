"""The workspace itself: every package is a real ament_python package colcon recognises."""
import pathlib
import subprocess

from catkin_pkg.package import parse_package

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ['quad_sim', 'altitude_lqr', 'pareto_planner', 'analysis']


def test_colcon_lists_every_package_as_ament_python():
    out = subprocess.run(['colcon', 'list', '--base-paths', 'src', 'tests'], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout
    types = dict((line.split()[0], line.split()[-1]) for line in out.splitlines() if line)
    for name in PACKAGES + ['system_tests']:
        assert types.get(name) == '(ros.ament_python)', out


def test_package_xml_parses_with_valid_maintainer():
    for name in PACKAGES:
        pkg = parse_package(str(ROOT / 'src' / name / 'package.xml'))
        assert pkg.name == name
        assert pkg.get_build_type() == 'ament_python'
        assert all('@' in m.email for m in pkg.maintainers)
        assert (ROOT / 'src' / name / 'resource' / name).exists()
        cfg = (ROOT / 'src' / name / 'setup.cfg').read_text()
        assert f'install_scripts=$base/lib/{name}' in cfg


def test_colcon_meta_is_used():
    """colcon.meta orders the system tests after every package they start (build deps)."""
    out = subprocess.run(['colcon', 'info', '--base-paths', 'src', 'tests',
                          '--packages-select', 'system_tests'], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout
    build = next(line for line in out.splitlines() if line.strip().startswith('build:'))
    assert set(build.split()[1:]) == set(PACKAGES)
    assert "pytest-args: ['-p', 'no:cacheprovider', '-v']" in out
