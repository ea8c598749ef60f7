"""The four ament_python packages are installable: package.xml names a rosdep key for every
module a package imports, every node has an installed entry point with the right interpreter,
and setup.py installs the workspace files (config, graph files, vehicles, scenarios) to share/.

The import scan reads the source, so package.xml stays true as imports change; a module that is
neither the standard library, a ROS package nor in MODULE_KEYS fails here until it is mapped.
"""
import ast
import configparser
import os
import re
from pathlib import Path
import runpy
import sys
import xml.etree.ElementTree as ET

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ('quad_plant', 'quad_control', 'quad_navigation', 'quad_msgs_tools')

# Third-party Python modules -> rosdep key (keys as in rosdistro's rosdep/python.yaml).
MODULE_KEYS = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'numba': 'python3-numba',
    'control': 'python-control-pip',      # python-control: rosdep has no python3-control key
    'rosbags': 'python3-rosbags-pip',     # PyPI only; rosdep installs it with pip
    'lz4': 'python3-rosbags-pip',         # bag/recover.py, lazily: a dependency of rosbags
    'backports': 'python3-rosbags-pip',   # backports.zstd, idem
    'compression': None,                  # compression.zstd: standard library from Python 3.14
    'websockets': 'python3-websockets',   # live/client.py
    'google': 'python3-protobuf',         # google.protobuf, live/client.py
    'tqdm': 'python3-tqdm',               # core/sweep.py: the sweep's progress bar
}
# Modules without any rosdep key: package.xml names their pip package in a comment instead.
PIP_ONLY = {
    'foxglove': 'foxglove-sdk',           # live_view (optional node)
    'distributed': 'distributed',         # quad-sweep --engine dask (core/sweep.py)
    'pyarrow': 'pyarrow',                 # quad-sweep --out *.parquet (optional, lazily)
}
ROS_MODULES = ('rclpy', 'ament_index_python')
ROS_SUFFIXES = ('_msgs', '_srvs', '_interfaces')
# exec_depends no module of the package imports directly, and why they are still run-time deps
RUNTIME_ONLY = {
    'quad_control': {'rclpy'},   # its nodes are rclpy nodes, built through quad_msgs_tools
}
# Imports package.xml cannot declare: quad_plant depends on quad_msgs_tools, and declaring the
# reverse too is a cycle that stops colcon ("Unable to order packages topologically").
# quad_msgs_tools imports quad_plant's vehicle file, layout and params (graph runner, lifecycle,
# live view): a break of the layering, listed here so that it stays visible until it is gone.
UNDECLARABLE = {
    'quad_msgs_tools': {'quad_plant'},
}
# modules with a main() that are deliberately no console script
NOT_ENTRY_POINTS = {
    'quad_msgs_tools.compose',       # the graph runner's --composed process (python -m)
    'quad_msgs_tools.live.layout',   # regenerates ros2_ws/config/foxglove_layout.json (source)
    'quad_msgs_tools.live.client',   # a protocol check for tests and terminals (python -m)
}


def _modules_imported(pkg: str) -> dict[str, set[str]]:
    """Top-level module name -> the files of the package importing it (lazy imports too)."""
    out: dict[str, set[str]] = {}
    for path in sorted((REPO / pkg / pkg).rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            else:
                continue
            for name in names:
                out.setdefault(name.split('.')[0], set()).add(path.name)
    return out


def _rosdep_key(module: str) -> str | None:
    """The key package.xml must list for an imported module (None: nothing to list)."""
    if module in sys.stdlib_module_names or module == '__future__':
        return None
    if module.startswith('quad_') or module in ROS_MODULES or module.endswith(ROS_SUFFIXES):
        return module
    if module in PIP_ONLY:
        return None
    if module not in MODULE_KEYS:
        raise KeyError(module)
    return MODULE_KEYS[module]


def _run_depends(pkg: str) -> set[str]:
    root = ET.parse(REPO / pkg / 'package.xml').getroot()
    return {e.text.strip() for tag in ('exec_depend', 'depend') for e in root.iter(tag)}


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_xml_has_a_key_for_every_import(pkg):
    depends = _run_depends(pkg)
    undeclarable = UNDECLARABLE.get(pkg, set())
    missing = {}
    for module, files in _modules_imported(pkg).items():
        try:
            key = _rosdep_key(module)
        except KeyError:
            pytest.fail(f'{pkg} imports {module!r} ({", ".join(sorted(files))}): add its rosdep '
                        'key to MODULE_KEYS and to package.xml')
        if key is not None and key != pkg and key not in depends | undeclarable:
            missing[key] = sorted(files)
    assert undeclarable <= set(_modules_imported(pkg)), 'UNDECLARABLE is stale: remove it'
    assert not undeclarable & depends, f'{pkg}: {undeclarable & depends} is a cycle for colcon'
    assert not missing, f'{pkg}/package.xml lacks <exec_depend> for {missing}'
    text = (REPO / pkg / 'package.xml').read_text()
    for module, pip_name in PIP_ONLY.items():
        if module in _modules_imported(pkg):
            assert f'pip install {pip_name}' in text, f'{pkg}/package.xml: say how to get {module}'


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_xml_lists_nothing_the_package_does_not_use(pkg):
    used = {_rosdep_key(m) for m in _modules_imported(pkg)} | RUNTIME_ONLY.get(pkg, set())
    stale = _run_depends(pkg) - used
    assert not stale, f'{pkg}/package.xml depends on {sorted(stale)}, which nothing imports'


def _setup_kwargs(pkg: str, monkeypatch) -> dict:
    """The keyword arguments setup.py passes to setuptools.setup (run in its own folder, as
    colcon and pip do)."""
    import setuptools
    seen = {}
    monkeypatch.setattr(setuptools, 'setup', lambda **kw: seen.update(kw))
    monkeypatch.chdir(REPO / pkg)
    runpy.run_path(str(REPO / pkg / 'setup.py'), run_name='__main__')
    return seen


#: a module's main(): written out, or made by quad_msgs_tools.process.node_main
_HAS_MAIN = re.compile(r'^(def main\(|main = node_main\()', re.M)


def _main_modules(pkg: str) -> set[str]:
    """Dotted names of the package's modules that have a main() and a __main__ guard."""
    out = set()
    for path in (REPO / pkg / pkg).rglob('*.py'):
        text = path.read_text()
        if _HAS_MAIN.search(text) and "if __name__ == '__main__':" in text:
            out.add('.'.join(path.relative_to(REPO / pkg).with_suffix('').parts))
    return out - NOT_ENTRY_POINTS


@pytest.mark.parametrize('pkg', PACKAGES)
def test_every_node_and_tool_has_an_installed_entry_point(pkg, monkeypatch):
    scripts = _setup_kwargs(pkg, monkeypatch)['entry_points']['console_scripts']
    targets = {}
    for line in scripts:
        name, _, target = (s.strip() for s in line.partition('='))
        module, _, func = target.partition(':')
        targets[module] = name
        assert func == 'main', line
        src = REPO / pkg / (module.replace('.', os.sep) + '.py')
        assert src.is_file() and _HAS_MAIN.search(src.read_text()), f'{line}: no {module}.main'
    assert _main_modules(pkg) - set(targets) == set(), f'{pkg}: modules without a console script'


@pytest.mark.parametrize('pkg', PACKAGES)
def test_entry_points_install_to_lib_and_run_the_python_on_path(pkg):
    cfg = configparser.ConfigParser()
    cfg.read(REPO / pkg / 'setup.cfg')
    # `ros2 run PKG NAME` looks in lib/PKG; the interpreter is the active one (the venv's or the
    # system's), never the one colcon happens to run in
    assert cfg['install']['install_scripts'] == f'$base/lib/{pkg}'
    assert cfg['develop']['script_dir'] == f'$base/lib/{pkg}'
    assert cfg['build_scripts']['executable'] == '/usr/bin/env python3'


def _installed(kwargs: dict, pkg: str) -> dict[str, bytes]:
    """Install path -> content of every data file setup.py declares."""
    out = {}
    for dest, files in kwargs['data_files']:
        for f in files:
            out[f'{dest}/{os.path.basename(f)}'] = (REPO / pkg / f).read_bytes()
    return out


def test_workspace_files_are_installed_to_share(monkeypatch):
    tools = _installed(_setup_kwargs('quad_msgs_tools', monkeypatch), 'quad_msgs_tools')
    plant = _installed(_setup_kwargs('quad_plant', monkeypatch), 'quad_plant')
    ws = REPO / 'ros2_ws'
    want = {f'share/quad_msgs_tools/{p.relative_to(ws).as_posix()}': p.read_bytes()
            for folder in ('config', 'scenarios') for p in (ws / folder).rglob('*')
            if p.is_file() and not p.name.startswith('.')}
    assert {'share/quad_msgs_tools/config/graph.yaml', 'share/quad_msgs_tools/config/plant.yaml',
            'share/quad_msgs_tools/scenarios/missions/demo_square.yaml',
            'share/quad_msgs_tools/scenarios/profiles/fbw_demo.yaml'} <= set(want)
    assert {k: v for k, v in tools.items() if k.startswith('share/quad_msgs_tools/')
            and not k.endswith('/package.xml')} == want
    vehicles = {f'share/quad_plant/vehicles/{p.name}': p.read_bytes()
                for p in (ws / 'config' / 'vehicles').glob('*.yaml')}
    assert {k: v for k, v in plant.items() if '/vehicles/' in k} == vehicles
    for pkg, files in (('quad_msgs_tools', tools), ('quad_plant', plant)):
        assert f'share/ament_index/resource_index/packages/{pkg}' in files
        assert f'share/{pkg}/package.xml' in files
