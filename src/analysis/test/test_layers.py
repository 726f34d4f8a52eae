"""The analysis package split by concern, each subpackage importing only those below it."""
import ast
import pathlib

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / 'analysis'
#: bottom to top: recording and bag I/O, graph access; the paper's analysis (with the offline
#: flights it re-flies); outputs (figures, report, analyze); study orchestration (experiment)
LAYERS = [{'bags', 'graph'}, {'paper'}, {'outputs'}, {'study'}]
LEVEL = {sub: i for i, layer in enumerate(LAYERS) for sub in layer}


def _analysis_imports(path: pathlib.Path) -> set[str]:
    """Subpackages of analysis that a module imports."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module] + [f'{node.module}.{a.name}' for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            parts = name.split('.')
            if parts[0] == 'analysis' and len(parts) > 1 and parts[1] in LEVEL:
                out.add(parts[1])
    return out


def test_every_module_is_in_a_subpackage_of_a_layer():
    top = {p.stem for p in PACKAGE.glob('*.py')} - {'__init__'}
    assert top == set(), f'modules outside the subpackages: {top}'
    subs = {p.name for p in PACKAGE.iterdir() if (p / '__init__.py').is_file()}
    assert subs == set(LEVEL), subs ^ set(LEVEL)


def test_no_module_imports_a_layer_above_its_own():
    for path in PACKAGE.glob('*/*.py'):
        own = path.parent.name
        for imported in _analysis_imports(path):
            assert LEVEL[imported] <= LEVEL[own], (
                f'{own}/{path.name} (layer {LEVEL[own]}) imports analysis.{imported} '
                f'(layer {LEVEL[imported]})')
