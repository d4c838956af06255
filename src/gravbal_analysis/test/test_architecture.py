"""The package's architecture, checked from its source: layers, no import circles, and a core
that never imports rclpy."""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / 'gravbal_analysis'
NAME = 'gravbal_analysis'
#: sub-packages from the bottom up; each may import only from those before it (and itself)
LAYERS = ('core', 'models', 'mechanisms', 'robots', 'analysis', 'live', 'bag', 'nodes', 'cli')
#: the sub-packages that may import rclpy (the ROS 2 nodes and the command line)
ROS = ('nodes', 'cli')


def module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix('')
    parts = list(rel.parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


def imports(path: Path):
    """(imported module, line) of every import in a file, module-level or inside functions."""
    mod = module_name(path)
    package = mod if path.name == '__init__.py' else mod.rsplit('.', 1)[0]
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')
                base = base[:len(base) - node.level + 1]
                target = '.'.join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            if node.module is None or node.level and not node.module:
                for a in node.names:            # from . import x: x may be a module
                    yield f'{target}.{a.name}', node.lineno
            else:
                yield target, node.lineno


def internal_graph():
    modules = {module_name(p): p for p in PKG.rglob('*.py')}
    graph = {}
    for m, p in modules.items():
        deps = set()
        for target, _ in imports(p):
            while target and target not in modules:     # from mod import name
                target = target.rpartition('.')[0]
            if target and target != m and target.startswith(NAME + '.'):
                deps.add(target)
        graph[m] = deps
    return modules, graph


def layer(mod: str) -> str:
    parts = mod.split('.')
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in LAYERS) else ''


def test_every_module_is_in_a_layer():
    modules, _ = internal_graph()
    loose = [m for m in modules if m != NAME and layer(m) not in LAYERS]
    assert not loose, f'modules outside the sub-packages {LAYERS}: {loose}'


def test_no_import_circles():
    _, graph = internal_graph()
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = 'open'
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 'open':
                cycles.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d, stack)
        stack.pop()
        state[m] = 'done'
    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert not cycles, 'import circles: ' + '; '.join(' -> '.join(c) for c in cycles)


def test_circle_detection_finds_a_planted_circle(monkeypatch):
    # the check above must be able to fail: plant a -> b -> a in the graph it walks
    graph = {'x.a': {'x.b'}, 'x.b': {'x.a'}}
    monkeypatch.setattr(sys.modules[__name__], 'internal_graph', lambda: ({}, graph))
    with pytest.raises(AssertionError, match='x.a -> x.b -> x.a'):
        test_no_import_circles()


def test_layers_import_only_downwards():
    _, graph = internal_graph()
    bad = []
    for m, deps in graph.items():
        if not layer(m):
            continue
        for d in deps:
            if layer(d) and LAYERS.index(layer(d)) > LAYERS.index(layer(m)):
                bad.append(f'{m} imports {d}')
    assert not bad, '\n'.join(sorted(bad))


def test_core_never_imports_rclpy_in_source():
    bad = []
    for p in PKG.rglob('*.py'):
        m = module_name(p)
        if layer(m) in ROS:
            continue
        bad += [f'{m}:{line} imports {t}' for t, line in imports(p)
                if t == 'rclpy' or t.startswith('rclpy.')]
    assert not bad, '\n'.join(bad)


def test_core_import_loads_no_rclpy():
    """Importing every module outside nodes/ and cli/ leaves rclpy unloaded (also indirectly)."""
    modules = sorted(m for m in internal_graph()[0] if layer(m) not in ROS)
    code = ('import importlib, sys\n'
            f'for m in {modules!r}:\n    importlib.import_module(m)\n'
            "print(sorted(k for k in sys.modules if k == 'rclpy' or k.startswith('rclpy.')))\n")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=PKG.parent, check=True)
    assert out.stdout.strip() == '[]', out.stdout
