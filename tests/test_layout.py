"""The library never depends on the application: nothing under polo/ imports runners/ or Hydra's
callback machinery, no runtime module imports the test fixtures (polo/testing), the RL
environment (polo/rl) is free of Hydra and OmegaConf, the package has no import cycle and its
modules stay within the size targets of docs/architecture.md."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _imports(folder: Path):
    """(file, imported module) of every import statement of the ``.py`` files under ``folder``."""
    for path in sorted(folder.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for name in names:
                yield path.relative_to(ROOT), name


def _offenders(folder: Path, packages: tuple[str, ...]) -> list[str]:
    return [f"{path}: {name}" for path, name in _imports(folder)
            if any(name == p or name.startswith(p + ".") for p in packages)]


def test_library_does_not_import_runners():
    assert not _offenders(ROOT / "polo", ("runners",))


def test_hydra_callbacks_live_in_the_application():
    assert not _offenders(ROOT / "polo", ("hydra.experimental",))


def test_rl_env_is_free_of_hydra():
    assert not _offenders(ROOT / "polo" / "rl", ("hydra", "omegaconf"))


def test_runtime_modules_do_not_import_the_test_fixtures():
    offenders = _offenders(ROOT / "polo", ("polo.testing",))
    assert not [o for o in offenders if not o.startswith("polo/testing/")]


def _module_graph() -> dict[str, set[str]]:
    """polo's modules -> the polo modules each imports anywhere in its body (function-level and
    ``TYPE_CHECKING`` imports included; ``from pkg import mod`` counts ``pkg.mod``)."""
    files = {".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__"): p
             for p in (ROOT / "polo").rglob("*.py")}
    graph: dict[str, set[str]] = {m: set() for m in files}
    for mod, path in files.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
            else:
                continue
            for name in names:
                while name and name not in files:
                    name = name.rpartition(".")[0]
                # a package's __init__ importing its own submodules is not a dependency back
                if name and name != mod and not name.startswith(mod + "."):
                    if not mod.startswith(name + ".") or files[name].name != "__init__.py":
                        graph[mod].add(name)
    return graph


def test_the_package_has_no_import_cycle():
    graph = _module_graph()
    state: dict[str, int] = {}  # 1 = on the current path, 2 = done
    cycles: list[list[str]] = []

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                cycles.append(path[path.index(n):] + [n])
            elif n not in state:
                visit(n, path + [n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycles, cycles[:5]


def test_module_sizes_stay_within_the_layout_targets():
    lines = {p.relative_to(ROOT).as_posix(): len(p.read_text().splitlines())
             for folder in ("polo", "runners") for p in (ROOT / folder).rglob("*.py")}
    runners = {k: v for k, v in lines.items() if k.startswith("runners/")}
    assert sum(runners.values()) <= 1600, sum(runners.values())
    assert not {k: v for k, v in runners.items() if v > 250}
    assert not {k: v for k, v in lines.items() if v > 500}
