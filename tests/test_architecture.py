"""The cores stay ROS-free, and every node module opens with its interface card."""
import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ('quad_plant', 'quad_control', 'quad_navigation', 'quad_msgs_tools')
CORE_FILES = sorted(p for pkg in PACKAGES for p in (REPO / pkg / pkg / 'core').glob('*.py'))
# node modules: *_node.py files with a main() (layer_node.py is the layers' shared base, no node)
NODE_FILES = sorted(p for pkg in PACKAGES for p in (REPO / pkg / pkg).rglob('*_node.py')
                    if '\ndef main(' in p.read_text())


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split('.')[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split('.')[0])
    return names


@pytest.mark.parametrize('path', CORE_FILES, ids=lambda p: str(p.relative_to(REPO)))
def test_core_never_imports_ros(path):
    bad = {n for n in _imports(path)
           if n in ('rclpy', 'rosbags', 'quad_msgs_tools', 'builtin_interfaces')
           or n.endswith('_msgs') or n.endswith('_srvs')}
    assert not bad, f'{path.name} imports {bad}'


@pytest.mark.parametrize('path', NODE_FILES, ids=lambda p: str(p.relative_to(REPO)))
def test_node_module_has_interface_card(path):
    doc = ast.get_docstring(ast.parse(path.read_text())) or ''
    assert len(doc.splitlines()) >= 4, f'{path.name} has no interface card'
    assert any(w in doc for w in ('Publishes', 'Subscribes', 'Topics')), path.name
    assert 'Parameters' in doc, path.name
    assert "if __name__ == '__main__':" in path.read_text(), path.name


def test_there_are_cores_and_nodes():
    assert len(CORE_FILES) >= 5 and len(NODE_FILES) >= 2
