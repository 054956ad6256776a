"""pyproject.toml's ``test`` extra lists every package the tests import: the imports of
python/tests/*.py (``import x``, ``from x import``, ``pytest.importorskip("x")``) mapped to
their distributions must all be hfmc itself, the standard library, a runtime dependency or
in the extra (read from the installed wheel's metadata, which is built from pyproject)."""

from __future__ import annotations

import ast
import importlib.metadata as md
import importlib.util
import re
import sys
from pathlib import Path
from typing import Dict, List, Set

import pytest

HERE = Path(__file__).resolve().parent


def _top_level_imports(path: Path) -> Set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: Set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "importorskip"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            names.add(node.args[0].value.split(".")[0])
    return names


def _requirements() -> Dict[str, List[str]]:
    """Requirement names of the installed hfmc by extra ('' = runtime)."""
    out: Dict[str, List[str]] = {}
    for req in md.requires("hfmc") or []:
        name = re.split(r"[ ;<>=!~\[]", req, maxsplit=1)[0].lower()
        m = re.search(r"extra\s*==\s*['\"]([^'\"]+)['\"]", req)
        out.setdefault(m.group(1) if m else "", []).append(name)
    return out


def _distributions_of(mod: str, known: Dict[str, List[str]]) -> Set[str]:
    """The distributions that provide the top-level module `mod`: from
    ``packages_distributions()``, else (cmeel packages such as ``pin`` install under
    ``cmeel.prefix`` and declare no top level) the distribution whose files hold the
    module's origin."""
    if mod in known:
        return {_norm(d) for d in known[mod]}
    spec = importlib.util.find_spec(mod)
    if spec is None or spec.origin is None:
        return set()
    origin = Path(spec.origin).resolve()
    found = set()
    for dist in md.distributions():
        for f in dist.files or []:
            if f.name == origin.name and Path(str(dist.locate_file(f))).resolve() == origin:
                found.add(_norm(dist.metadata["Name"]))
    return found


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


@pytest.mark.skipif(sys.version_info < (3, 10), reason="needs sys.stdlib_module_names")
def test_every_test_import_is_in_the_test_extra() -> None:
    reqs = _requirements()
    allowed = {_norm(n) for n in reqs.get("", []) + reqs.get("test", [])}
    assert "pytest" in allowed and "pin" in allowed, reqs
    local = {p.stem for p in HERE.glob("*.py")}  # conftest, sibling test modules
    dists = md.packages_distributions()
    missing = {}
    for path in sorted(HERE.glob("*.py")):
        for mod in _top_level_imports(path):
            if mod in sys.stdlib_module_names or mod in local or mod == "hfmc":
                continue
            provided = _distributions_of(mod, dists)
            if not provided & allowed:
                missing.setdefault(mod, []).append(path.name)
    assert not missing, f"imported by the tests but not in the `test` extra: {missing}"
