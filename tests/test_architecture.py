"""The structure the design depends on, checked on the source: the core imports nothing above it, no
module-level import circles, and no model's name outside its own module (implementations aside)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from pbm import registry

ROOT = Path(__file__).parents[1]
PACKAGES = ("pbm", "models", "comparisons", "reports", "grading", "reference_impl", "adapters", "benchmarks")
ABOVE_THE_CORE = {"comparisons", "grading", "reference_impl", "adapters", "reports", "models", "benchmarks"}


def imports(path: Path, module_level_only: bool = False) -> set[str]:
    """Absolute names of the modules ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = path.relative_to(ROOT).with_suffix("").parts
    nodes = tree.body if module_level_only else list(ast.walk(tree))
    out = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(package[: len(package) - node.level])
                name = f"{base}.{node.module}" if node.module else base
                out.add(name)
                out.update(f"{name}.{a.name}" for a in node.names)
            elif node.module:
                out.add(node.module)
                out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


def modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for f in (ROOT / pkg).rglob("*.py"):
            parts = f.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return out


def test_the_core_imports_nothing_above_it():
    for f in (ROOT / "pbm").glob("*.py"):
        if f.name == "cli.py":  # the command line wires the layers together
            continue
        above = {name for name in imports(f) if name.split(".")[0] in ABOVE_THE_CORE}
        assert not above, f"{f.name} imports {sorted(above)}"


def test_no_module_level_import_circles():
    mods = modules()
    graph = {m: {n for n in imports(f, module_level_only=True) if n in mods and n != m} for m, f in mods.items()}
    seen: dict[str, int] = {}  # 1 on the stack, 2 done

    def visit(m: str, stack: list[str]) -> None:
        seen[m] = 1
        for n in graph[m]:
            if seen.get(n) == 1:
                cycle = stack[stack.index(n):] + [n] if n in stack else [m, n]
                raise AssertionError(f"import circle: {' → '.join(cycle)}")
            if n not in seen:
                visit(n, [*stack, n])
        seen[m] = 2

    for m in graph:
        if m not in seen:
            visit(m, [m])


def test_no_model_is_named_outside_its_module():
    """Model names appear as strings only in the spec modules (models/), and in implementations (the
    reference and the adapters say which models they run, and their outputs share some names), the
    benchmarks' bare loops and the tests."""
    names = set(registry.models())
    pattern = re.compile(r"""["'](%s)["']""" % "|".join(sorted(names, key=len, reverse=True)))
    implementations = {"models", "adapters", "reference_impl", "benchmarks"}
    for mod, f in modules().items():
        if mod.split(".")[0] in implementations:
            continue
        found = set(pattern.findall(f.read_text(encoding="utf-8")))
        assert not found, f"{mod} names the model(s) {sorted(found)}"


def test_a_model_module_names_no_other_model():
    """Each spec module names only its own model (a parameter may share another model's name: the
    hovercraft's "inertia")."""
    specs = registry.models()
    pattern = re.compile(r"""["'](%s)["']""" % "|".join(sorted(specs, key=len, reverse=True)))
    for name, spec in specs.items():
        f = ROOT / "models" / f"{name}.py"
        if not f.exists():
            continue
        others = set(pattern.findall(f.read_text(encoding="utf-8"))) - {name} - set(spec.params)
        assert not others, f"models/{name}.py names {sorted(others)}"


def test_the_docs_adding_a_model_names_what_exists():
    """docs/architecture.md's "Adding a model" is the tested path: every file and folder it names (a
    backticked path without placeholders) exists, the toy model first, and the test that walks it is named."""
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    section = text.split("## Adding a model", 1)[1].split("\n## ", 1)[0]
    paths = [p for p in re.findall(r"`([\w./-]+/[\w./-]*)`", section) if "<" not in p and "my_" not in p]
    assert paths and paths[0] == "tests/fixtures/toy_model", paths
    missing = [p for p in paths if not (ROOT / p).exists()]
    assert not missing, missing
    assert "tests/test_new_model.py" in paths and "tests/fixtures/model_template" in paths
