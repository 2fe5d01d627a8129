"""The package's rooms: which module may import which (a static check of the import graph).

The classic report and the variants' overview sit side by side (their shared building blocks
are ``floats.analysis.page``, the choice between them ``floats.analysis.build``): neither
imports the other back. The core (``fuzzy``, ``sim``, ``control``) imports no CLI, storage,
analysis, dask or gymnasium. Every import counts, also those inside functions.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "floats"
CORE = ("fuzzy", "sim", "control")
FORBIDDEN = ("floats.cli", "floats.experiment", "floats.analysis", "dask", "distributed",
             "gymnasium")


def _module_name(path: Path) -> str:
    if not path.is_relative_to(SRC.parent):
        return path.stem
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path) -> set[str]:
    """Every module ``path`` imports (top level and inside functions), as dotted names; a
    ``from pkg import name`` also counts as ``pkg.name`` (it may be a module)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    name = _module_name(path)
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return out


def graph() -> dict[str, set[str]]:
    return {_module_name(p): imports_of(p) for p in SRC.rglob("*.py")}


def test_imports_of_sees_imports_inside_functions(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("import os\n\n\ndef g():\n    from floats.analysis import report\n")
    assert imports_of(f) == {"os", "floats.analysis", "floats.analysis.report"}


def test_report_and_variants_do_not_import_each_other():
    g = graph()
    assert "floats.analysis.page" in g
    report, variants = g["floats.analysis.report"], g["floats.analysis.variants"]
    both = ("floats.analysis.variants" in report, "floats.analysis.report" in variants)
    assert not all(both), "analysis.report and analysis.variants import each other"
    assert not any(m.startswith("floats.analysis.build") for m in report | variants)


def test_the_page_blocks_import_neither_page_kind():
    page = graph()["floats.analysis.page"]
    assert not page & {"floats.analysis.report", "floats.analysis.variants",
                       "floats.analysis.build"}


@pytest.mark.parametrize("pkg", CORE)
def test_the_core_imports_no_cli_storage_analysis_dask_gym(pkg):
    bad = {mod: sorted(m for m in deps if m.split(".")[0] in FORBIDDEN
                       or any(m == f or m.startswith(f + ".") for f in FORBIDDEN))
           for mod, deps in graph().items() if mod.startswith(f"floats.{pkg}")}
    assert not {m: b for m, b in bad.items() if b}


def test_the_kernel_modules_form_no_circle():
    g = graph()
    kernels = [m for m in g if m.startswith("floats.fuzzy._")]
    seen: dict[str, int] = {}

    def visit(m, stack):
        if seen.get(m) == 1:
            raise AssertionError("import circle: " + " -> ".join(stack + [m]))
        if seen.get(m) == 2 or m not in g:
            return
        seen[m] = 1
        for d in sorted(g[m]):
            if d in g and d.startswith("floats.fuzzy._") and d != m:
                visit(d, stack + [m])
        seen[m] = 2

    for m in kernels:
        visit(m, [])


def test_the_command_starts_without_numpy():
    """``import floats.cli`` (every ``floats`` command, ``--help`` and a usage error too)
    loads no numpy: each command imports what it needs when it runs (numpy's import and its
    BLAS threads were most of ``floats --version``'s 0.15 s). numpy is loaded by the
    command, after ``floats._forkserver.one_blas_thread`` has set its BLAS threads to one."""
    import subprocess
    import sys

    code = ("import os, sys; os.environ.pop('OPENBLAS_NUM_THREADS', None); import floats.cli; "
            "print('numpy' in sys.modules, os.environ.get('OPENBLAS_NUM_THREADS'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "1"]
