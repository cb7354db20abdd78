"""The layering: floors by folder, imports at module top, a pure bottom floor.

Floors (``ARCHITECTURE.md``): 1 ``core``; 2 ``scenes``, ``solvers``,
``correction``, ``metrics``; 3 ``harness.runner``, ``reports``; 4
``harness.cli`` (and ``harness``'s own ``__main__``).  A module imports only
from its own floor or below.
"""
import ast
import os
import subprocess
import sys

from .conftest import ROOT

PACKAGES = ("core", "scenes", "solvers", "correction", "metrics", "reports", "harness")

FLOORS = {"core": 1, "scenes": 2, "solvers": 2, "correction": 2, "metrics": 2,
          "harness.runner": 3, "reports": 3, "harness.cli": 4, "harness": 4}

#: Within floor 2 a package may use another only where the arrow is listed
#: here (no cycles): the oracle builds curves from the scenes' own line
#: definitions.
DOMAIN_ARROWS = {("solvers", "scenes")}

#: Function-local imports of project modules that are deliberate, with the
#: reason.  Empty: every project import sits at module top.
LAZY_ALLOWED: dict[tuple[str, str], str] = {}


def _modules():
    for pkg in PACKAGES:
        for p in sorted((ROOT / pkg).rglob("*.py")):
            rel = p.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield ".".join(parts), p


def _imports(mod, path):
    """``(imported module, is_top_level, line)`` for every project import of one file."""
    tree = ast.parse(path.read_text())
    top = {id(n) for n in tree.body}
    is_pkg = path.name == "__init__.py"
    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                b = base[:len(base) - (node.level - 1)]
                names = [".".join(b + ([node.module] if node.module else []))]
            else:
                names = [node.module]
        else:
            continue
        for name in names:
            if name.split(".")[0] in PACKAGES:
                yield name, id(node) in top, node.lineno


def _floor(mod):
    for key in sorted(FLOORS, key=len, reverse=True):
        if mod == key or mod.startswith(key + "."):
            return key, FLOORS[key]
    raise AssertionError(f"{mod} is on no floor")


def test_no_function_local_project_imports():
    local = {}
    for mod, path in _modules():
        for name, top, line in _imports(mod, path):
            if not top:
                local[(mod, name)] = f"{path.relative_to(ROOT)}:{line}"
    assert set(local) <= set(LAZY_ALLOWED), {k: v for k, v in local.items() if k not in LAZY_ALLOWED}


def test_every_import_goes_to_the_same_floor_or_below():
    bad = []
    for mod, path in _modules():
        here, fl = _floor(mod)
        for name, _, line in _imports(mod, path):
            there, fl2 = _floor(name)
            pk, pk2 = here.split(".")[0], there.split(".")[0]
            if fl2 > fl:
                bad.append(f"{path.relative_to(ROOT)}:{line}: {mod} (floor {fl}) imports {name} (floor {fl2})")
            elif fl == fl2 == 2 and pk != pk2 and (pk, pk2) not in DOMAIN_ARROWS:
                bad.append(f"{path.relative_to(ROOT)}:{line}: {mod} imports {name}, a sibling domain package")
    assert not bad, "\n".join(bad)


def test_bottom_floor_imports_without_llvm_or_mitsuba(tmp_path):
    """No usable LLVM (only a fake LLVM 15) and no DRJIT_LIBLLVM_PATH: the pure floors import,
    the CLI lists the lens models, and none of it loads mitsuba or drjit."""
    (tmp_path / "libLLVM-15.so.1").write_bytes(b"")
    env = {k: v for k, v in os.environ.items() if k != "DRJIT_LIBLLVM_PATH"}
    env["HARNESS_LLVM_SEARCH_PATH"] = str(tmp_path)
    code = ("import sys\n"
            "import core.lens, core.views, core.geometry, core.errors\n"
            "assert not {'mitsuba', 'drjit', 'cv2'} & set(sys.modules), sorted(sys.modules)\n"
            "import solvers, correction, metrics, scenes.render, harness.cli, reports.report\n"
            "assert not {'mitsuba', 'drjit'} & set(sys.modules)\n"
            "print(len(core.lens.MODELS))\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout.strip()) >= 9
    r = subprocess.run([sys.executable, "-m", "harness", "lens"], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0 and "equidistant" in r.stdout, r.stderr


def test_no_llvm_is_one_line_exit_2_when_mitsuba_is_needed(tmp_path):
    (tmp_path / "libLLVM-15.so.1").write_bytes(b"")
    env = {k: v for k, v in os.environ.items() if k != "DRJIT_LIBLLVM_PATH"}
    env["HARNESS_LLVM_SEARCH_PATH"] = str(tmp_path)
    r = subprocess.run([sys.executable, "-m", "harness", "render", "--size", "32", "--spp", "4",
                        "--out", str(tmp_path / "o")], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "libllvm19" in lines[0] and "found: 15" in lines[0], r.stderr
