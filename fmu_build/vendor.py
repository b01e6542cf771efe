"""Copy a pure-Python package under another top-level name, rewriting its absolute self-imports.

pythonfmu puts every FMU's ``resources/`` folder on ``sys.path`` of one shared interpreter, and a
host written in Python (fmpy, the tests) may already have imported the repository's ``model``.
Each FMU therefore carries its own copy of ``model`` named e.g. ``aquamoor_test_problem_3fa2c1_model``
so two FMUs (of different scenes or different model versions) never share or shadow modules.

Only ``import``/``from ... import`` statements are rewritten (relative imports are kept as they
are); string references such as ``importlib.import_module("model.x")`` cannot be rewritten safely
and make ``vendor_package`` fail loudly.
"""
from __future__ import annotations

import ast
import re
import shutil
from pathlib import Path


class VendorError(RuntimeError):
    pass


def _offsets(source: bytes) -> list[int]:
    starts, pos = [0], 0
    for line in source.splitlines(keepends=True):
        pos += len(line)
        starts.append(pos)
    return starts


def _rewrite_import(node: ast.stmt, old: str, new: str) -> str | None:
    def renamed(mod: str) -> str:
        return new + mod[len(old):]

    def is_ours(mod: str | None) -> bool:
        return mod is not None and (mod == old or mod.startswith(old + "."))

    if isinstance(node, ast.ImportFrom):
        if node.level or not is_ours(node.module):
            return None
        return "FROM"  # handled in rewrite_source: only the first name after `from` changes
    if isinstance(node, ast.Import):
        if not any(is_ours(a.name) for a in node.names):
            return None
        parts = []
        for a in node.names:
            if not is_ours(a.name):
                parts.append(ast.unparse(ast.Import(names=[a])))
            elif a.asname:
                parts.append(f"import {renamed(a.name)} as {a.asname}")
            else:  # `import model.x.y` binds the name `model` to the top package
                if a.name != old:
                    parts.append(f"import {renamed(a.name)}")
                parts.append(f"import {new} as {old}")
        return "; ".join(parts)
    return None


def rewrite_source(source: str, old: str, new: str, filename: str = "<src>") -> str:
    """``source`` with every absolute import of package ``old`` (or its submodules) renamed."""
    tree = ast.parse(source, filename)
    # string module references in import calls: import_module("model.x"), __import__("model")
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            fname = ast.unparse(node.func)
            if fname.endswith(("import_module", "__import__", "find_spec")):
                for arg in node.args:
                    if isinstance(arg, ast.Constant) and isinstance(arg.value, str) and (
                            arg.value == old or arg.value.startswith(old + ".")):
                        raise VendorError(f"{filename}:{node.lineno}: dynamic import of {arg.value!r} "
                                          "cannot be vendored; use a relative import")
    data = source.encode("utf-8")
    starts = _offsets(data)
    edits = []
    for node in ast.walk(tree):
        text = _rewrite_import(node, old, new) if isinstance(node, (ast.Import, ast.ImportFrom)) else None
        if text is not None:
            a = starts[node.lineno - 1] + node.col_offset
            b = starts[node.end_lineno - 1] + node.end_col_offset
            if text == "FROM":  # keeps line numbers and comments of multi-line from-imports
                m = re.match(rb"from(\s|\\\n)+" + re.escape(old.encode()) + rb"\b", data[a:b])
                if m is None:
                    raise VendorError(f"{filename}:{node.lineno}: cannot parse this import")
                b = a + m.end()
                text = data[a:a + m.end() - len(old)].decode() + new
            edits.append((a, b, text.encode("utf-8")))
    for a, b, text in sorted(edits, reverse=True):
        data = data[:a] + text + data[b:]
    out = data.decode("utf-8")
    ast.parse(out, filename)  # still valid Python
    return out


def vendor_package(src: Path, dest_parent: Path, new_name: str) -> Path:
    """Copy package directory ``src`` to ``dest_parent/new_name`` with rewritten imports."""
    src = Path(src)
    old = src.name
    dest = Path(dest_parent) / new_name
    if dest.exists():
        shutil.rmtree(dest)
    # compiled kernels travel as built extensions (*.so); their generated C stays behind
    shutil.copytree(src, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.pyo", ".*", "*.c",
                                                             "*.html"))
    for f in sorted(dest.rglob("*.py")):
        text = f.read_text(encoding="utf-8")
        f.write_text(rewrite_source(text, old, new_name, str(f.relative_to(dest_parent))), encoding="utf-8")
    return dest


def remaining_imports(pkg_dir: Path, old: str) -> list[str]:
    """Absolute imports of ``old`` still present under ``pkg_dir`` (should be empty)."""
    found = []
    for f in Path(pkg_dir).rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            mods = []
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                mods = [node.module]
            found += [f"{f}:{node.lineno}: {m}" for m in mods if m == old or m.startswith(old + ".")]
    return found
