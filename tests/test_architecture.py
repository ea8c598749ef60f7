"""The cores stay ROS-free, the nodes stay thin, and every node module opens with its card.

Core purity (STYLE habit 1) is checked on the import graph, not file by file:
- every ``*/core/`` package is read recursively (sub-packages too);
- relative imports (``from ..angle_node import x``) are resolved to module names;
- ``importlib.import_module('...')`` and ``__import__('...')`` count as imports, and a dynamic
  import whose name is not a string literal is refused outright (it cannot be checked);
- imports are followed transitively through the project's own modules, including the parent
  packages' ``__init__`` that an import runs: a core module may reach only other core modules
  (and the packages' ``__init__``), never a node, a wrapper helper or ROS.

Nodes stay thin (habit 1: params -> config, msg <-> dataclass, timers, pub/sub): a ``*_node.py``
module never imports the numerical libraries a control law or a design needs (scipy, python-
control, numba), never multiplies by a gain (a name ``k_*``/``*gain*``), and stays within a code
budget (non-blank, non-comment, non-docstring lines).
"""
import ast
from pathlib import Path
import re

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ('quad_plant', 'quad_control', 'quad_navigation', 'quad_msgs_tools')
# node modules: *_node.py files with a main(), written out or made by process.node_main
# (layer_node.py is the layers' shared base, no node)
_MAIN = re.compile(r'^(def main\(|main = node_main\()', re.M)
NODE_FILES = sorted(p for pkg in PACKAGES for p in (REPO / pkg / pkg).rglob('*_node.py')
                    if _MAIN.search(p.read_text()))
ALL_NODE_LIKE = sorted(p for pkg in PACKAGES for p in (REPO / pkg / pkg).rglob('*_node.py'))


def _module_index() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the four packages."""
    out = {}
    for pkg in PACKAGES:
        root = REPO / pkg
        for f in (root / pkg).rglob('*.py'):
            rel = f.relative_to(root).with_suffix('')
            parts = rel.parts[:-1] if rel.name == '__init__' else rel.parts
            out['.'.join(parts)] = f
    return out


MODULES = _module_index()
FORBIDDEN_ROOTS = ('rclpy', 'rosbags', 'builtin_interfaces', 'rosidl_runtime_py', 'rmw',
                   'launch', 'launch_ros', 'ament_index_python', 'domain_coordinator')


def _is_ros(name: str) -> bool:
    root = name.split('.')[0]
    return root in FORBIDDEN_ROOTS or root.endswith('_msgs') or root.endswith('_srvs') \
        or root.startswith('rosidl')


def _is_core(name: str) -> bool:
    parts = name.split('.')
    return parts[0] in PACKAGES and len(parts) >= 2 and parts[1] == 'core'


def _package_of(module: str) -> str:
    """The package a module's relative imports resolve against."""
    f = MODULES.get(module)
    return module if f is not None and f.name == '__init__.py' else module.rpartition('.')[0]


def _resolve_relative(module: str, level: int, name: str | None) -> str:
    base = _package_of(module).split('.')
    if level > 1:
        base = base[:-(level - 1)]
    return '.'.join(base + ([name] if name else []))


def _with_parents(name: str) -> list[str]:
    """``a.b.c`` runs a/__init__, a/b/__init__ and a/b/c: all three are imported."""
    parts = name.split('.')
    return ['.'.join(parts[:i]) for i in range(1, len(parts) + 1)]


def imports_of(module: str, source: str | None = None) -> tuple[set[str], list[str]]:
    """(imported module names incl. parents, problems) of one module of the project.

    ``source`` (default: the module's file) lets a test check a fault without writing it.
    """
    text = MODULES[module].read_text() if source is None else source
    tree = ast.parse(text)
    names: set[str] = set()
    problems: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                names.update(_with_parents(a.name))
        elif isinstance(node, ast.ImportFrom):
            base = (_resolve_relative(module, node.level, node.module) if node.level
                    else node.module or '')
            if base:
                names.update(_with_parents(base))
            for a in node.names:
                sub = f'{base}.{a.name}' if base else a.name
                if sub in MODULES:            # `from pkg import submodule`
                    names.update(_with_parents(sub))
        elif isinstance(node, ast.Call):
            f = node.func
            fname = f.attr if isinstance(f, ast.Attribute) else getattr(f, 'id', '')
            if fname not in ('import_module', '__import__'):
                continue
            arg = node.args[0] if node.args else None
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                target = arg.value
                if target.startswith('.'):
                    level = len(target) - len(target.lstrip('.'))
                    target = _resolve_relative(module, level, target.lstrip('.') or None)
                names.update(_with_parents(target))
            else:
                problems.append(f'line {node.lineno}: {fname}() with a computed name '
                                f'({ast.unparse(arg) if arg is not None else "no argument"})')
    return names, problems


def core_violations(start: str, overrides: dict[str, str] | None = None) -> list[str]:
    """Follow the project's imports from a core module; list every way it reaches ROS or a
    non-core module of the project (with the import chain)."""
    overrides = overrides or {}
    seen = {start}
    queue = [(start, (start,))]
    bad = []
    while queue:
        mod, chain = queue.pop(0)
        names, problems = imports_of(mod, overrides.get(mod))
        bad += [f'{" -> ".join(chain)}: {p}' for p in problems]
        for n in sorted(names):
            if _is_ros(n):
                bad.append(f'{" -> ".join(chain)} imports {n}')
            elif n in MODULES:
                if not _is_core(n) and n not in PACKAGES:   # a package's __init__ is allowed
                    bad.append(f'{" -> ".join(chain)} imports the non-core module {n}')
                elif n not in seen:                         # ... and followed like a core
                    seen.add(n)
                    queue.append((n, chain + (n,)))
    return bad


def test_module_index_sees_every_core():
    cores = {m for m in MODULES if _is_core(m)}
    for pkg in PACKAGES:
        files = list((REPO / pkg / pkg / 'core').rglob('*.py'))
        assert len([m for m in cores if m.startswith(f'{pkg}.core')]) == len(files), pkg
    assert len(cores) >= 20


@pytest.mark.parametrize('module', sorted(m for m in MODULES if _is_core(m)))
def test_core_never_reaches_ros(module):
    bad = core_violations(module)
    assert not bad, '\n'.join(bad)


@pytest.mark.parametrize('fault, needle', [
    ('from ..angle_node import AngleControllerNode\n', 'non-core module quad_control.angle_node'),
    ('from .. import layer_node\n', 'non-core module quad_control.layer_node'),
    ('import importlib\nROS = importlib.import_module("rclpy")\n', 'imports rclpy'),
    ('X = __import__("std_msgs.msg")\n', 'imports std_msgs'),
    ('import importlib\nNAME = "rcl" + "py"\nimportlib.import_module(NAME)\n', 'computed name'),
    ('def later():\n    from quad_msgs_tools import qos\n', 'non-core module quad_msgs_tools.qos'),
])
def test_the_checker_catches_what_it_must(fault, needle):
    # a fault written into one core module (in memory) is seen from that module and from a core
    # module that imports it (transitively)
    src = MODULES['quad_control.core.mixer'].read_text() + '\n' + fault
    over = {'quad_control.core.mixer': src}
    assert any(needle in b for b in core_violations('quad_control.core.mixer', over))
    via = core_violations('quad_control.core.angle', over)    # angle imports the mixer
    assert any(needle in b and 'quad_control.core.angle -> quad_control.core.mixer' in b
               for b in via), via


def test_a_relative_import_inside_core_resolves_to_core():
    names, _ = imports_of('quad_control.core.angle', 'from .mixer import Mixer\n'
                          'from ...quad_plant import core\n')
    assert 'quad_control.core.mixer' in names


@pytest.mark.parametrize('path', NODE_FILES, ids=lambda p: str(p.relative_to(REPO)))
def test_node_module_has_interface_card(path):
    doc = ast.get_docstring(ast.parse(path.read_text())) or ''
    assert len(doc.splitlines()) >= 4, f'{path.name} has no interface card'
    assert any(w in doc for w in ('Publishes', 'Subscribes', 'Topics')), path.name
    assert 'Parameters' in doc, path.name
    assert "if __name__ == '__main__':" in path.read_text(), path.name


# -- nodes stay thin -------------------------------------------------------------------------

NUMERIC_LIBS = ('scipy', 'control', 'numba')
GAIN_NAME = re.compile(r'^(k_[a-z0-9]|gain|kp$|ki$|kd$)', re.IGNORECASE)
#: code lines (non-blank, non-comment, non-docstring) a node module may have
NODE_CODE_BUDGET = 400
#: over budget, with the reason (the fix is a core module, not a bigger budget)
OVER_BUDGET: dict[str, str] = {}


def code_lines(text: str) -> int:
    tree = ast.parse(text)
    doc = set()
    for n in ast.walk(tree):
        body = getattr(n, 'body', None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) and \
                isinstance(getattr(body[0], 'value', None), ast.Constant) and \
                isinstance(body[0].value.value, str):
            doc.update(range(body[0].lineno, body[0].end_lineno + 1))
    return sum(1 for i, line in enumerate(text.splitlines(), 1)
               if line.strip() and not line.strip().startswith('#') and i not in doc)


def _name(n) -> str:
    if isinstance(n, ast.Name):
        return n.id
    if isinstance(n, ast.Attribute):
        return n.attr
    if isinstance(n, ast.Subscript) and isinstance(n.slice, ast.Constant):
        return str(n.slice.value)
    return ''


def control_law_smells(text: str) -> list[str]:
    """Numerical libraries imported, or a product with a gain, in a node module."""
    tree = ast.parse(text)
    out = []
    for n in ast.walk(tree):
        if isinstance(n, (ast.Import, ast.ImportFrom)):
            mods = [a.name for a in n.names] if isinstance(n, ast.Import) else [n.module or '']
            out += [f'line {n.lineno}: imports {m}' for m in mods
                    if m.split('.')[0] in NUMERIC_LIBS]
        elif isinstance(n, ast.BinOp) and isinstance(n.op, ast.Mult):
            if any(GAIN_NAME.match(_name(s)) for s in (n.left, n.right)):
                out.append(f'line {n.lineno}: {ast.unparse(n)}')
    return out


@pytest.mark.parametrize('path', ALL_NODE_LIKE, ids=lambda p: str(p.relative_to(REPO)))
def test_no_control_law_in_nodes(path):
    smells = control_law_smells(path.read_text())
    assert not smells, f'{path.name}: ' + '; '.join(smells)


def test_control_law_check_catches_a_gain_product():
    assert control_law_smells('u = self.cfg["k_v_rad_per_m_s"] * (v_ref - v)\n')
    assert control_law_smells('from scipy.linalg import solve_discrete_are\n')
    assert not control_law_smells('cfg = Config(k_v_rad_per_m_s=c["k_v_rad_per_m_s"])\n')


@pytest.mark.parametrize('path', [
    pytest.param(p, marks=pytest.mark.xfail(strict=True, reason=OVER_BUDGET[p.name]))
    if p.name in OVER_BUDGET else p for p in ALL_NODE_LIKE],
    ids=lambda p: str(p.relative_to(REPO)))
def test_node_code_budget(path):
    n = code_lines(path.read_text())
    assert n <= NODE_CODE_BUDGET, f'{path.name}: {n} code lines > {NODE_CODE_BUDGET}'


def test_there_are_cores_and_nodes():
    assert len(NODE_FILES) >= 10
