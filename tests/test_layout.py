"""The architecture, checked from the source: the layers import one way, no cycles, no sys.path edits, no classes
hidden behind module ``__getattr__`` factories, and the scripts are never imported.

Layers (README, "What is where"), each importing only itself and the ones before it:

    crane_env.physics  <-  crane_env.envs  <-  agents.control  <-  agents.evaluation  <-  agents.learning
        <-  agents.sweep
    crane_env.physics  <-  crane_env.studies

Only agents.learning imports torch / Stable-Baselines3.  The check reads every import statement, including those
inside functions (a function-local import is still a dependency).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("crane_env", "agents")

# (module prefix, rank): a module may import our modules whose rank is <= its own (and the same layer).
LAYERS = {
    "crane_env.physics": 0,
    "crane_env.envs": 1,
    "crane_env": 1,  # the package facade registers the envs
    "agents.control": 2,
    "agents.evaluation": 3,
    "agents.learning": 4,
    "agents.sweep": 5,  # Ray Tune over the training runs (imports Ray only when a sweep runs)
    "agents": 4,  # the package facade: controllers, and load_policy on call
}
#: Utilities of no layer, importable from everywhere, importing nothing of ours.
UTILITIES = {"crane_env.docblocks"}
#: crane_env.studies is a side branch on the physics.
STUDIES = "crane_env.studies"
LEARNING_ONLY = {"torch", "stable_baselines3", "sb3_contrib", "rl_zoo3", "tensorboard"}
PHYSICS_THIRD_PARTY = {"numpy", "scipy", "numba"}


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _sources() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            out[_module_name(path)] = path
    return out


SOURCES = _sources()


def _imports(name: str, path: Path) -> set[str]:
    """Absolute names of every module ``name`` imports (``from a import b`` gives a.b if that is a module of ours,
    else a)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            found.add(mod)
            for alias in node.names:
                if f"{mod}.{alias.name}" in SOURCES:
                    found.add(f"{mod}.{alias.name}")
    return found


GRAPH = {name: _imports(name, path) for name, path in SOURCES.items()}


def _rank(name: str):
    if name in UTILITIES:
        return None
    if name == STUDIES or name.startswith(STUDIES + "."):
        return "studies"
    best = max((p for p in LAYERS if name == p or name.startswith(p + ".")), key=len)
    return LAYERS[best]


def _ours(mod: str) -> bool:
    return mod.split(".")[0] in PACKAGES


def test_the_layout_has_the_documented_layers():
    for prefix in ("crane_env.physics", "crane_env.envs", "crane_env.studies", "agents.control", "agents.evaluation",
                   "agents.learning"):
        assert prefix in SOURCES, f"missing package {prefix}"
    assert len(SOURCES) > 25


@pytest.mark.parametrize("name", sorted(SOURCES))
def test_imports_go_one_way(name):
    rank = _rank(name)
    bad = []
    for mod in sorted(GRAPH[name]):
        if not _ours(mod):
            continue
        target = _rank(mod)
        if target is None:  # a utility
            continue
        if rank is None:
            bad.append(mod)  # utilities import nothing of ours
        elif rank == "studies":
            if target != "studies" and target != 0:
                bad.append(mod)
        elif target == "studies" or target > rank:
            bad.append(mod)
    assert not bad, f"{name} imports {bad} from a higher layer (README: What is where)"


@pytest.mark.parametrize("name", sorted(SOURCES))
def test_only_the_learning_layer_imports_torch_or_sb3(name):
    third = {m.split(".")[0] for m in GRAPH[name] if not _ours(m)}
    if _rank(name) not in (4, 5):
        assert not third & LEARNING_ONLY, f"{name} imports {sorted(third & LEARNING_ONLY)}"
    if _rank(name) == "studies":
        assert "gymnasium" not in third, f"{name} imports gymnasium (the studies run on the physics only)"
    if _rank(name) == 0:
        import sys

        stdlib = set(sys.stdlib_module_names) | {"__future__"}
        assert third <= PHYSICS_THIRD_PARTY | stdlib, f"physics module {name} imports {sorted(third - stdlib)}"


def test_no_import_cycles():
    """No two of our modules depend on each other, directly or through others (package facades excepted, which
    import their submodules by design)."""
    facades = {n for n, p in SOURCES.items() if p.name == "__init__.py"}
    edges = {n: {m for m in GRAPH[n] if m in SOURCES and m not in facades} for n in SOURCES if n not in facades}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in edges.get(n, ()):
            if state.get(m) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(m):] + [m]))
            if m not in state:
                visit(m)
        stack.pop()
        state[n] = 2

    for n in sorted(edges):
        if n not in state:
            visit(n)


def _python_files():
    for path in sorted(ROOT.rglob("*.py")):
        if ".venv" in path.parts or "build" in path.parts:
            continue
        yield path


def test_no_sys_path_edits_anywhere():
    offenders = []
    for path in _python_files():
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr in ("insert", "append", "extend") \
                    and isinstance(node.value, ast.Attribute) and node.value.attr == "path" \
                    and isinstance(node.value.value, ast.Name) and node.value.value.id == "sys":
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not offenders, f"sys.path edits: {offenders}"


def test_no_module_level_getattr_factories():
    """Classes are defined at module top level where grep and IDEs find them, not built behind __getattr__."""
    offenders = []
    for name, path in SOURCES.items():
        tree = ast.parse(path.read_text())
        if any(isinstance(n, ast.FunctionDef) and n.name == "__getattr__" for n in tree.body):
            offenders.append(name)
        for fn in (n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)):
            if any(isinstance(c, ast.ClassDef) for c in ast.walk(fn)):
                offenders.append(f"{name}.{fn.name} defines a class")
    assert not offenders, offenders


def test_tests_and_modules_never_import_the_scripts():
    offenders = []
    for path in list((ROOT / "tests").glob("*.py")) + [SOURCES[n] for n in SOURCES]:
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            offenders += [f"{path.relative_to(ROOT)}:{node.lineno} imports {n}" for n in names
                          if n in ("train", "evaluate")]
    assert not offenders, offenders


def test_every_jit_module_is_in_the_cache_digest():
    """cached_njit keys the numba cache on the sources in JIT_SOURCES; a jit module missing there would get
    stale machine code after an edit of a module it calls."""
    from crane_env.physics._jit import JIT_SOURCES

    users = set()
    for name, path in SOURCES.items():
        text = path.read_text()
        assert "njit(cache=True" not in text, f"{name}: use cached_njit, not njit(cache=True)"
        if name.startswith("crane_env") and ("@cached_njit" in text or "cached_njit(" in text) \
                and not path.name == "_jit.py":
            users.add(str(path.relative_to(ROOT / "crane_env")))
    assert users <= set(JIT_SOURCES), f"add {sorted(users - set(JIT_SOURCES))} to JIT_SOURCES"
    assert users, "no compiled modules found"


def test_importing_the_package_changes_no_file_and_no_numba_setting(tmp_path):
    """Importing crane_env (in a fresh process) writes or deletes nothing in the package's folders and leaves
    numba's threading layer as it was."""
    import subprocess
    import sys

    def snapshot():
        return {p: p.stat().st_mtime_ns for p in (ROOT / "crane_env").rglob("*") if p.is_file()}

    before = snapshot()
    code = ("import numba; before = numba.config.THREADING_LAYER; import crane_env, crane_env.envs.vector_env; "
            "import gymnasium as gym; gym.make_vec('LadleCrane-v0', num_envs=2, vectorization_mode='vector_entry_point'); "
            "assert numba.config.THREADING_LAYER == before, numba.config.THREADING_LAYER")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path, timeout=300)
    after = snapshot()
    changed = sorted(str(p.relative_to(ROOT)) for p in set(before) | set(after)
                     if before.get(p) != after.get(p) and p.suffix not in (".nbi", ".nbc", ".pyc"))
    deleted = sorted(str(p.relative_to(ROOT)) for p in set(before) - set(after))
    assert not changed and not deleted, (changed, deleted)
