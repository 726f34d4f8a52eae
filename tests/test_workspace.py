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


#: Python modules that are not ROS packages, by their rosdep key.
PYTHON_KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
               'matplotlib': 'python3-matplotlib', 'threadpoolctl': 'python3-threadpoolctl',
               'casadi': 'casadi', 'mcap': 'mcap', 'mcap_ros2': 'mcap_ros2',
               'rosbags': 'python3-rosbags', 'catkin_pkg': 'python3-catkin-pkg',
               'pytest': 'python3-pytest'}


def _imports(files) -> set[str]:
    import ast
    names = set()
    for f in files:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names.add(node.module.split('.')[0])
    return names


def _ros_packages() -> set[str]:
    import rclpy
    share = pathlib.Path(rclpy.__file__).resolve().parents[4] / 'share'
    return {p.parent.name for p in share.glob('*/package.xml')} | set(PACKAGES) | {
        'launch', 'launch_ros'}


def test_package_xml_declares_every_dependency_the_code_imports():
    ros = _ros_packages()
    for name in PACKAGES + ['system_tests']:
        root = ROOT / 'tests' if name == 'system_tests' else ROOT / 'src' / name
        pkg = parse_package(str(root / 'package.xml'))
        run = {d.name for d in pkg.exec_depends + pkg.build_export_depends}
        test = run | {d.name for d in pkg.test_depends}
        code = [f for f in root.rglob('*.py') if 'test' not in f.relative_to(root).parts[0]
                and f.name != 'setup.py'] if name != 'system_tests' else [
            f for f in root.rglob('*.py') if f.parent.name != 'tests']
        tests = [f for f in root.rglob('*.py') if f not in code and f.name != 'setup.py']
        for files, declared, kind in ((code, run, 'exec_depend'), (tests, test, 'test_depend')):
            for module in _imports(files) - {name}:
                key = PYTHON_KEYS.get(module, module if module in ros else None)
                if key is not None:
                    assert key in declared, f'{name}: imports {module}, no {kind} {key}'
