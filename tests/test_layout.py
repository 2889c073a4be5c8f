"""The library never depends on the application: nothing under polo/ imports runners/ or Hydra's
callback machinery, no runtime module imports the test fixtures (polo/testing), and the RL
environment (polo/rl) is free of Hydra and OmegaConf."""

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
