"""The package layering of docs/architecture.md, read from the import statements of the sources."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "symctl"

#: package -> the symctl packages it may import (docs/architecture.md, "Layers"); the utility
#: modules errors / validate / fileio / streams / memo are open to every package.  Read down the
#: table, data flows URDF -> model -> functions -> sim / controllers -> results -> metrics -> tables.
ALLOWED = {
    # the foundations: nothing of symctl below them
    "symbolic": set(),               # it owns the tree types (symctl.symbolic.tree) robots build
    "codegen": set(),                # CasADi / C code generation, the compiled-kernel cache
    "actuators": set(),
    "traj": set(),                   # IK takes a robot object, it does not import the package
    "observe": set(),
    "metrics": set(),
    # models and the optimizers
    "robots": {"symbolic"},
    "compare": {"robots", "symbolic"},  # a spec is compared with a loaded robot's functions
    "optim": {"codegen"},            # the metaheuristics and their C solve (a compiled kernel)
    # the MPC machinery: its problem, solvers and compiled cost; it calls the optimizers
    "mpc": {"optim", "codegen"},
    # the controllers (an NNMPC builds an MPC problem; the ADRC an observer; exports generate C)
    "control": {"mpc", "optim", "codegen", "observe", "traj"},
    "stability": {"control", "symbolic"},
    # the simulators drive robots with controllers through actuators
    "sim": {"actuators", "codegen", "control", "robots", "symbolic", "traj"},
    "nn": {"control", "sim", "traj"},  # the predictor's training data is simulated
    # the studies and the tools above everything
    "study": {"actuators", "compare", "control", "metrics", "mpc", "nn", "observe", "optim", "robots", "sim",
              "traj"},
    "bench": {"codegen", "control", "mpc", "nn", "optim", "robots", "sim", "symbolic", "traj"},
    "cli": {"bench", "codegen", "compare", "nn", "robots", "stability", "study"},
}
UTILITIES = {"errors", "validate", "fileio", "streams", "memo"}


def _imported_packages(package: str) -> set[str]:
    found = set()
    for path in (PACKAGE / package).rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                if node.level == 0 and node.module and node.module.startswith("symctl."):
                    found.add(node.module.split(".")[1])
                elif node.level >= 2 and node.module:  # from ..sim import x inside symctl/<package>/
                    found.add(node.module.split(".")[0])
                elif node.level >= 2:
                    found.update(alias.name for alias in node.names)
            elif isinstance(node, ast.Import):
                found.update(a.name.split(".")[1] for a in node.names if a.name.startswith("symctl."))
    return found - {package} - UTILITIES


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_package_imports_only_its_layer(package):
    assert _imported_packages(package) - ALLOWED[package] == set()


def test_every_package_has_a_row_in_the_layer_table():
    """A new sub-package states its layer: without a row it would escape the check."""
    packages = {d.name for d in PACKAGE.iterdir() if (d / "__init__.py").is_file()}
    assert packages == set(ALLOWED)


def test_the_layer_table_is_one_way():
    """The allowed directions themselves admit no cycle (a cycle in the table would let two
    packages import each other, each within its row)."""
    assert _cycles({p: set(allowed) for p, allowed in ALLOWED.items()}) == []


def test_the_import_reader_sees_upward_imports():
    """The reader is not blind: symctl.sim imports the controllers' base and the codegen."""
    assert {"control", "codegen", "robots"} <= _imported_packages("sim")


MAX_FUNCTION_LINES = 80


def _long_functions(root: Path) -> list:
    import ast

    long = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long.append(f"{path.relative_to(root.parent)}:{node.lineno} {node.name} ({lines} lines)")
    return long


def test_no_function_is_longer_than_80_lines():
    """Short functions (the house style): a longer one is split into named steps."""
    assert _long_functions(PACKAGE) == []


def test_the_length_reader_finds_a_long_function(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "m.py").write_text("def short():\n    return 1\n\n\ndef long():\n" + "    x = 1\n" * 80 + "    return x\n")
    assert _long_functions(pkg) == ["pkg/m.py:5 long (82 lines)"]


def _private_imports(root: Path) -> list:
    """``from symctl.<other package>... import _name`` statements (relative ones resolved): a
    package's private names are its own."""
    out = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        own = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.ImportFrom):
                continue
            if node.level == 0:
                if not (node.module or "").startswith(root.name + "."):
                    continue
                target = node.module.split(".")[1]
            else:
                target = own if node.level == 1 or len(rel.parts) > node.level else (node.module or "").split(".")[0]
            out += [f"{rel}:{node.lineno} {a.name} from {target}" for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__") and target != own]
    return out


def test_no_private_name_is_imported_from_another_package():
    assert _private_imports(PACKAGE) == []


def test_the_private_import_reader_finds_one(tmp_path):
    root = tmp_path / "symctl"
    (root / "a").mkdir(parents=True)
    (root / "b").mkdir()
    (root / "a" / "x.py").write_text("def _hidden():\n    return 1\n")
    (root / "a" / "y.py").write_text("from .x import _hidden\n")  # the same package: allowed
    (root / "b" / "z.py").write_text("from symctl.a.x import _hidden\nfrom ..a.x import _hidden as h\n")
    assert _private_imports(root) == ["b/z.py:1 _hidden from a", "b/z.py:2 _hidden from a"]


def _module_graph(root: Path) -> dict:
    """{module: the symctl modules it imports (at any depth: module or function level)}; a
    submodule's import of its own package's __init__ is not an edge (Python runs it first)."""
    mods = {}
    for path in root.rglob("*.py"):
        parts = path.relative_to(root.parent).with_suffix("").parts
        mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph = {m: set() for m in mods}
    for m, path in mods.items():
        package = m.split(".") if path.name == "__init__.py" else m.split(".")[:-1]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                base = node.module if node.level == 0 else ".".join(
                    package[:len(package) - node.level + 1] + ([node.module] if node.module else []))
                names = [base] + [f"{base}.{a.name}" for a in node.names] if base else []
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            graph[m] |= {t for t in names if t in mods and t != m and not m.startswith(t + ".")}
    return graph


def _cycles(graph: dict) -> list:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_two_modules_import_each_other():
    assert _cycles(_module_graph(PACKAGE)) == []


def test_the_cycle_reader_finds_a_cycle(tmp_path):
    root = tmp_path / "symctl"
    (root / "a").mkdir(parents=True)
    (root / "a" / "__init__.py").write_text("")
    (root / "a" / "x.py").write_text("def f():\n    from .y import g\n")
    (root / "a" / "y.py").write_text("from symctl.a.x import f\n")
    (root / "a" / "z.py").write_text("from . import x\n")
    assert _cycles(_module_graph(root)) == [["symctl.a.x", "symctl.a.y"]]


def test_no_two_packages_import_each_other():
    """Data flows one way between the sub-packages too (a cycle of packages can hide behind
    acyclic modules)."""
    modules = _module_graph(PACKAGE)
    top = lambda m: ".".join(m.split(".")[:2])  # noqa: E731
    packages = {}
    for m, targets in modules.items():
        packages.setdefault(top(m), set()).update(top(t) for t in targets if top(t) != top(m))
    for p in list(packages):
        packages[p] = {t for t in packages[p] if t in packages}
    assert _cycles(packages) == []


def test_no_cache_is_written_into_an_object_s_dict():
    """Caches are explicit objects (symctl.memo), not entries planted in ``obj.__dict__``."""
    planted = [f"{p.relative_to(PACKAGE.parent)}:{i}" for p in sorted(PACKAGE.rglob("*.py"))
               for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if "__dict__[" in line
               or "__dict__.setdefault" in line]
    assert planted == []


_ORIGIN_WORDS = ("survivor", "mutant", "bugfix")


def _origin_named(names) -> list[str]:
    """Test files named for how their tests were found rather than for a behaviour."""
    return sorted(n for n in names if n.startswith("test_") and any(w in n for w in _ORIGIN_WORDS))


def test_no_test_file_is_named_for_its_origin():
    assert _origin_named(p.name for p in Path(__file__).parent.glob("test_*.py")) == []


def test_the_origin_reader_finds_a_survivors_file():
    assert _origin_named(["test_pid.py", "test_control_survivors.py"]) == ["test_control_survivors.py"]
