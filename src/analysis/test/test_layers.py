"""The analysis package by concern, each layer importing only the layers below it."""
import ast
import pathlib

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / 'analysis'
#: bottom to top: recording, bag I/O and graph access; the paper's analysis (with the offline
#: flights it re-flies); outputs (figures, report, analyze); study orchestration (experiment)
LAYERS = [
    {'message_types', 'flight_record', 'bag_writer', 'bag_reader', 'recorder_node',
     'replay_cli', 'reindex_cli', 'flight_client', 'graph_launch'},
    {'offline_flights', 'spring', 'frontier', 'paper_results'},
    {'figures', 'report', 'analyze_cli'},
    {'study', 'offline_study', 'study_driver', 'graph_backend', 'experiment_cli'},
]


def _imports(path: pathlib.Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            parts = node.module.split('.')
            if parts[0] == 'analysis':
                out |= {parts[1]} if len(parts) > 1 else {a.name for a in node.names}
        elif isinstance(node, ast.Import):
            out |= {a.name.split('.')[1] for a in node.names
                    if a.name.startswith('analysis.')}
    return out


def test_every_module_has_a_layer():
    modules = {p.stem for p in PACKAGE.glob('*.py')} - {'__init__'}
    assert modules <= set().union(*LAYERS), modules - set().union(*LAYERS)


def test_no_module_imports_a_layer_above_its_own():
    level = {m: i for i, layer in enumerate(LAYERS) for m in layer}
    for path in PACKAGE.glob('*.py'):
        if path.stem == '__init__':
            continue
        for imported in _imports(path):
            assert level[imported] <= level[path.stem], (
                f'{path.stem} (layer {level[path.stem]}) imports {imported} '
                f'(layer {level[imported]})')
