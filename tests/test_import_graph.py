"""The package's layers: no import points up a layer, and no module imports itself round a cycle.

Layers, bottom up: the helpers (errors, validation, files, limits), ``model``, ``control``,
``loops``, ``config`` (the scenario: read, checked, written), ``experiments``, ``writers``
(the result files of the experiments' records), ``app``, and
on top the facade (``antislip`` itself, ``__main__``, the environments and the compatibility
paths of the flat layout). Every ``import`` is counted, at module level or
inside a function alike.
"""

from __future__ import annotations

import ast
from pathlib import Path

import antislip

PACKAGE = Path(antislip.__file__).resolve().parent
LAYERS = (
    "helpers", "model", "control", "loops", "config", "experiments", "writers", "app", "facade",
)  # fmt: skip
HELPERS = {
    "antislip.errors",
    "antislip._validate",
    "antislip.io",
    "antislip.names",
    "antislip._version",
    "antislip.result",
    "antislip.safe_files",
    "antislip.limits",
}
#: About 500 lines is where a module stops being readable in one sitting.
MAX_LINES = 520


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _layer(module: str) -> str:
    if module in HELPERS:
        return "helpers"
    parts = module.split(".")
    if len(parts) >= 2 and parts[1] in LAYERS:
        return parts[1]
    return "facade"


def _imports(module: str, path: Path, known: set[str]) -> set[str]:
    out: set[str] = set()
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            subs = [f"{base}.{a.name}" for a in node.names]
            # "from pkg import mod" imports mod; "from pkg import name" imports pkg
            names = [n if n in known else base for n in subs]
        else:
            continue
        for name in names:
            # the longest known module the name is (or lies in)
            while name and name not in known:
                name = name.rpartition(".")[0]
            if name and name != module:
                out.add(name)
    return out


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    known = set(mods)
    return {m: _imports(m, p, known) for m, p in mods.items()}


def test_no_import_points_up_a_layer() -> None:
    upward = [
        f"{m} ({_layer(m)}) imports {d} ({_layer(d)})"
        for m, deps in _graph().items()
        for d in sorted(deps)
        if LAYERS.index(_layer(d)) > LAYERS.index(_layer(m))
    ]
    assert upward == []


def test_the_environments_read_scenarios_without_the_command_line() -> None:
    into_app = [
        f"{m} imports {d}"
        for m, deps in _graph().items()
        if m.startswith("antislip.envs")
        for d in sorted(deps)
        if d.startswith("antislip.app")
    ]
    assert into_app == []


def test_no_import_cycle() -> None:
    graph = _graph()
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                cycles.append([*stack[stack.index(dep) :], dep])
            elif dep not in state:
                visit(dep, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert cycles == []


def test_the_check_sees_an_upward_import() -> None:
    # The graph must see real edges, or the two tests above would pass on anything.
    graph = _graph()
    assert "antislip.model.slip" in graph["antislip.model.integrate"]
    assert "antislip.app.cli" in graph["antislip.__main__"]
    assert any(d.startswith("antislip.control.") for d in graph["antislip.loops.step"])
    assert "antislip.config.loading" in graph["antislip.envs.setup"]


def test_modules_are_readable_in_one_sitting() -> None:
    long = {
        m: n for m, p in _modules().items() if (n := len(p.read_text().splitlines())) > MAX_LINES
    }
    assert long == {}


#: The flat modules of the first layout (deprecated re-exports, removed in 0.3.0): their
#: names are old import paths, kept on purpose beside the modules they point to.
FLAT_COMPAT = {"params", "roads", "slip", "plant", "controller", "learn", "tracking", "batch"}


def test_no_module_basename_repeats() -> None:
    seen: dict[str, list[str]] = {}
    for m, p in _modules().items():
        if p.name == "__init__.py" or (m.count(".") == 1 and p.stem in FLAT_COMPAT):
            continue
        seen.setdefault(p.stem, []).append(m)
    repeated = {k: v for k, v in seen.items() if len(v) > 1}
    assert repeated == {}, f"module basenames that repeat: {repeated}"


# -- who writes files -----------------------------------------------------------------------

#: Calls that write, create or remove a file, by the name called (``f(...)`` or ``x.f(...)``):
#: the atomic writers of ``antislip.io`` and ``antislip.safe_files``, numpy's and pathlib's
#: own, a figure's ``savefig`` and a record's ``save``.
_WRITES = frozenset({
    "write_npz", "write_json", "write_text", "write_bytes", "save_figure", "write_atomic_at",
    "write_checkpoint", "save", "savez", "savez_compressed", "savetxt", "tofile", "savefig",
    "mkdir", "unlink", "rmdir", "touch", "symlink_to", "hardlink_to",
})  # fmt: skip
#: ... and those of ``os`` and ``shutil`` (``os.replace``, ``shutil.rmtree``, ...).
_OS_WRITES = frozenset({"replace", "rename", "remove", "unlink", "link", "symlink", "makedirs",
                        "mkdir", "rmdir", "truncate"})  # fmt: skip
_SHUTIL_WRITES = frozenset({"copy", "copy2", "copyfile", "copytree", "move", "rmtree"})
#: ``os.open`` flags that write.
_WRITE_FLAGS = frozenset({"O_WRONLY", "O_RDWR", "O_CREAT", "O_TRUNC", "O_APPEND"})

#: Where experiments/ and control/ may write, each with why (nothing else may):
#: a record a user holds keeps its own ``save(path)``, a thin call into antislip.io's atomic
#: writers (README and examples call ``ctrl.save``), as ``RunResult.save`` in the helpers;
#: the study engine's chunk store is its restart state, written the moment a chunk is back.
WRITERS_BELOW = {
    "antislip.control.dhp_controller:DHPController.save": "the weights record's own save",
    "antislip.experiments.study:RunTable.save": "the run table's own save",
    "antislip.experiments.chunks:ChunkStore._open": "the chunk store's study.json",
    "antislip.experiments.chunks:ChunkStore._drop": "the chunk store drops another study",
    "antislip.experiments.chunks:ChunkStore.write": "the chunk store keeps a chunk",
    "antislip.experiments.chunks:_savez": "the chunk store's npz writer",
    "antislip.control.export_c:compiled_sizes": "compiles an export in a temporary folder to "
    "measure it; no result file",
}


def _opens_for_writing(call: ast.Call, name: str, base: str | None) -> bool:
    if name == "open" and base in (None, "io", "builtins"):  # open(path, "w"), Path.open("w")
        mode = call.args[1] if len(call.args) > 1 else None
        mode = next((k.value for k in call.keywords if k.arg == "mode"), mode)
        return not isinstance(mode, ast.Constant) or any(c in str(mode.value) for c in "wax+")
    if name == "open" and base == "os":  # os.open(path, flags): flags that write
        return any(isinstance(n, ast.Attribute) and n.attr in _WRITE_FLAGS
                   for n in ast.walk(call))  # fmt: skip
    if name == "open":  # path.open(...): a mode that writes
        mode = call.args[0] if call.args else None
        mode = next((k.value for k in call.keywords if k.arg == "mode"), mode)
        return isinstance(mode, ast.Constant) and any(c in str(mode.value) for c in "wax+")
    if base == "os":
        return name in _OS_WRITES
    if base == "shutil":
        return name in _SHUTIL_WRITES
    return name in _WRITES


def file_writes(source: str) -> list[tuple[str, str]]:
    """(function, what it calls) for every call in ``source`` that writes a file."""
    found: list[tuple[str, str]] = []

    def visit(node: ast.AST, where: str) -> None:
        for child in ast.iter_child_nodes(node):
            inner = where
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                inner = f"{where}.{child.name}" if where else child.name
            if isinstance(child, ast.Call):
                f = child.func
                name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
                base = f.value.id if isinstance(f, ast.Attribute) and isinstance(
                    f.value, ast.Name) else None  # fmt: skip
                if isinstance(f, ast.Attribute) and base is None:
                    base = "?"  # a method of an expression: path.open(...), (a / b).mkdir()
                if name and _opens_for_writing(child, name, base):
                    found.append((inner or "<module>", name))
            visit(child, inner)

    visit(ast.parse(source), "")
    return found


def test_no_experiment_or_controller_writes_a_file() -> None:
    # Experiments return records and controllers compute; each record's one writer is in
    # antislip.writers (or the record's own save). The places allowed are WRITERS_BELOW.
    found = {
        f"{m}:{where}": call
        for m, p in _modules().items()
        if _layer(m) in ("experiments", "control")
        for where, call in file_writes(p.read_text())
    }
    assert {k: v for k, v in found.items() if k not in WRITERS_BELOW} == {}
    assert set(WRITERS_BELOW) <= set(found), "an allowed writer is gone: drop it from the list"


def test_the_write_scan_sees_every_kind_of_write() -> None:
    # The check above must see real writes, or it would pass on anything.
    source = """
import os, shutil
import numpy as np
from antislip.io import write_json
def a(p): open(p, "w").write("x")
def b(p): open(p, mode="ab")
def c(p): np.savez(p, x=1)
def d(p): p.write_text("x")
def e(p): write_json(p, {})
class K:
    def f(self, p): os.replace(p, p)
    def g(self, p): shutil.rmtree(p)
def h(p): os.open(p, os.O_WRONLY | os.O_CREAT)
def i(p): (p / "x").open("w")
def j(fig, p): fig.savefig(p)
def fine(p): return open(p, "rb").read(), os.open(p, os.O_RDONLY), p.open(), dict.copy({})
"""
    where = [w for w, _ in file_writes(source)]
    assert where == ["a", "b", "c", "d", "e", "K.f", "K.g", "h", "i", "j"]
