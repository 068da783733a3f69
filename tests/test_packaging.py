"""The package as installed, and the layers of the code.

Everything installs under the one name ``rodplan`` (the repository's ``app/``,
``dsl/``, ``compiler/`` and ``solvers/`` become ``rodplan``, ``rodplan.dsl``,
``rodplan.compiler``, ``rodplan.solvers``), and imports run one way:
``dsl`` uses none of ours, ``compiler`` uses ``dsl``, ``solvers`` use both,
the app uses all three, and nothing imports ``bench``.
"""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"rodplan": "app", "rodplan.dsl": "dsl", "rodplan.compiler": "compiler",
           "rodplan.solvers": "solvers"}
"""Each installed package and the repository folder it comes from."""

MAY_IMPORT = {
    "rodplan.dsl": {"rodplan.dsl"},
    "rodplan.compiler": {"rodplan.dsl", "rodplan.compiler"},
    "rodplan.solvers": {"rodplan.dsl", "rodplan.compiler", "rodplan.solvers"},
    "rodplan": {"rodplan", "rodplan.dsl", "rodplan.compiler", "rodplan.solvers"},
}
"""The layer rules: the packages of ours each layer may import from."""

tomllib = pytest.importorskip("tomllib")


def modules() -> dict[str, Path]:
    """Every module of ours by its installed name, and its file."""
    out = {}
    for package, folder in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = path.relative_to(ROOT / folder).with_suffix("").parts
            name = ".".join((package, *parts))
            out[name.removesuffix(".__init__")] = path
    return out


def layer(module: str) -> str:
    for package in ("rodplan.dsl", "rodplan.compiler", "rodplan.solvers"):
        if module == package or module.startswith(package + "."):
            return package
    return "rodplan"


def imported(path: Path, module: str) -> set[str]:
    """Every module ``path`` imports (in functions and ``TYPE_CHECKING`` blocks too)."""
    is_package = path.name == "__init__.py"
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base[:len(base) - node.level + (1 if is_package else 0)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            out.add(name)
    return out


def test_every_package_folder_is_installed():
    configured = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert configured["package-dir"] == FOLDERS
    packages = {name for name, path in modules().items() if path.name == "__init__.py"}
    assert set(configured["packages"]) == packages


def test_imports_run_one_way():
    broken = []
    for module, path in modules().items():
        allowed = MAY_IMPORT[layer(module)]
        for name in imported(path, module):
            top = name.split(".")[0]
            if top in ("dsl", "compiler", "solvers", "bench", "app"):
                broken.append(f"{path.relative_to(ROOT)}: imports {name} (not a package "
                              "of the installed rodplan)")
            elif top == "rodplan" and name != "rodplan" and layer(name) not in allowed:
                broken.append(f"{path.relative_to(ROOT)}: {layer(module)} imports {name}")
    assert broken == []


def test_the_language_loads_without_the_rest(tmp_path):
    """``import rodplan.dsl`` runs the app's ``__init__`` (lazy) and nothing else of ours."""
    code = ("import sys, rodplan.dsl; ours = sorted(m for m in sys.modules if m == 'rodplan' "
            "or m.startswith('rodplan.') and not m.startswith('rodplan.dsl')); "
            "print(ours, 'casadi' in sys.modules)")
    completed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               check=True, cwd=tmp_path)
    assert completed.stdout.split() == ["['rodplan',", "'rodplan._version']", "False"]


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> Path:
    """What the wheel is built from, copied (the build writes into its source folder)."""
    setuptools = pytest.importorskip("setuptools")
    if int(setuptools.__version__.split(".")[0]) < 69:
        pytest.skip("the build needs setuptools >= 69 (the test extra installs it)")
    copy = tmp_path_factory.mktemp("source")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        if (ROOT / name).is_file():
            shutil.copy(ROOT / name, copy / name)
    for folder in FOLDERS.values():
        shutil.copytree(ROOT / folder, copy / folder,
                        ignore=shutil.ignore_patterns("__pycache__"))
    return copy


def build(source: Path, kind: str) -> Path:
    out = source / "dist"
    code = f"from setuptools import build_meta; print(build_meta.build_{kind}({str(out)!r}))"
    completed = subprocess.run([sys.executable, "-c", code], cwd=source, capture_output=True,
                               text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr[-2000:]
    return out / completed.stdout.split()[-1]


def test_the_wheel_installs_one_top_level_package_holding_every_module(source):
    with zipfile.ZipFile(build(source, "wheel")) as wheel:
        names = wheel.namelist()
    tops = {name.split("/")[0] for name in names}
    assert {top for top in tops if not top.endswith(".dist-info")} == {"rodplan"}
    expected = {str(Path(*module.split("."), *(("__init__",) if path.name == "__init__.py"
                                                else ()))) + ".py"
                for module, path in modules().items()}
    assert expected <= set(names)


def test_an_editable_install_maps_every_package_to_its_folder(source):
    """The editable wheel's finder, run alone (no site-packages): each package from its folder."""
    target = source / "editable"
    with zipfile.ZipFile(build(source, "editable")) as wheel:
        wheel.extractall(target)
    code = ("import site, sys, importlib.util as u; site.addsitedir(sys.argv[1]); "
            "print(*(u.find_spec(n).origin for n in sys.argv[2:]))")
    names = [*FOLDERS, "rodplan.compiler.terms.bounds"]
    completed = subprocess.run([sys.executable, "-S", "-I", "-c", code, str(target), *names],
                               capture_output=True, text=True, cwd=target)
    assert completed.returncode == 0, completed.stderr
    origins = [Path(origin) for origin in completed.stdout.split()]
    assert origins == [source / folder / "__init__.py" for folder in FOLDERS.values()] + \
        [source / "compiler" / "terms" / "bounds.py"]
