"""The layers of docs/design.md, held by reading the imports (ast) of every module:

    vdsiflc.cli, vdsiflc.commands   the command line and its commands (build FMUs, print, write folders)
    vdsiflc.documents               the reports and the README, from data
    vdsiflc.analysis                the paper's experiments and differences, computed
    vdsiflc (domain)                declarations, depth loop, scenarios, metrics, objectives, tuning, ...
    vdsiflc.fmu, cosim              the FMU build chain and the master, general: no UUV
    cosim.base                      the utilities beneath both (files and folders, numbers, TOML,
                                    documents, interrupts, streams, progress, budgets, the runner),
                                    with vdsiflc.paths and vdsiflc._version: they use neither

Arrows run down only. And the sizes the code keeps to: no function over 60 lines (Python or C), no module over
400 (generated code is not in the tree: it is written at build time)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ["commands", "documents", "analysis", "domain", "general", "base"]  # top to bottom
COMMANDS = {"vdsiflc.commands.simulate", "vdsiflc.commands.export", "vdsiflc.commands.reproduce",
            "vdsiflc.commands.tune", "vdsiflc.commands.pick"}


def modules() -> dict[str, Path]:
    found = {}
    for package in ("cosim", "vdsiflc"):
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def imports(path: Path) -> set[str]:
    """Every module this one imports, at the top or in a function, as dotted names."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)  # `from vdsiflc.fmu import builder`
    return {n for n in names if n.split(".")[0] in ("cosim", "vdsiflc")}


BASE = {"vdsiflc.paths", "vdsiflc._version"}  # where the product's files are, and its version: below everything


def in_build_chain(module: str) -> bool:
    return module == "vdsiflc.fmu" or module.startswith("vdsiflc.fmu.")


def in_base(module: str) -> bool:
    return module == "cosim.base" or module.startswith("cosim.base.")


def layer(module: str) -> str:
    if in_base(module) or module in BASE:
        return "base"
    if module.startswith("cosim") or in_build_chain(module):
        return "general"
    for name in ("commands", "documents", "analysis"):
        if module.startswith(f"vdsiflc.{name}"):
            return name
    return "commands" if module == "vdsiflc.cli" else "domain"


MODULES = modules()


def test_the_layers_are_all_there():
    assert {layer(m) for m in MODULES} == set(LAYERS)
    assert COMMANDS <= set(MODULES)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_run_down_the_layers(module):
    mine = LAYERS.index(layer(module))
    for imported in imports(MODULES[module]):
        target = next((m for m in (imported, imported.rpartition(".")[0]) if m in MODULES), None)
        if target is None or target == "vdsiflc":
            continue  # a name from a package's __init__ (vdsiflc.__version__ is vdsiflc._version's)
        assert LAYERS.index(layer(target)) >= mine, f"{module} ({layer(module)}) imports {target} ({layer(target)})"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("cosim")))
def test_the_master_knows_no_uuv(module):
    assert not any(i.startswith("vdsiflc") for i in imports(MODULES[module])), module


@pytest.mark.parametrize("module", sorted(m for m in MODULES if in_base(m)))
def test_the_utilities_use_neither_the_master_nor_the_build_chain(module):
    above = {i for i in imports(MODULES[module]) if not in_base(i) and i != "cosim"}
    assert not above, (module, above)


def test_the_utilities_load_without_the_master():
    import subprocess
    import sys

    code = ("import sys, cosim.base.command_line, cosim.base.result_folders, cosim.base.output_file; "
            "print(sorted(m for m in sys.modules if m.startswith('cosim') and not m.startswith('cosim.base')))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "['cosim']", done.stdout


@pytest.mark.parametrize("module", sorted(m for m in MODULES if in_build_chain(m)))
def test_the_build_chain_imports_nothing_of_the_product_but_paths_and_the_version(module):
    product = {i for i in imports(MODULES[module]) if i.startswith("vdsiflc") and not in_build_chain(i)}
    assert product <= {"vdsiflc.paths", "vdsiflc.paths.FMU_DIR", "vdsiflc.paths.FMU_SRC", "vdsiflc._version",
                       "vdsiflc._version.__version__"}, (module, product)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_only_the_command_line_imports_a_command(module):
    used = {i for i in imports(MODULES[module]) if i in COMMANDS or i.rpartition(".")[0] in COMMANDS}
    assert not used or module == "vdsiflc.cli", (module, used)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_module_over_400_lines_and_no_function_over_60(module):
    text = MODULES[module].read_text()
    assert len(text.splitlines()) <= 400, module
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            assert node.end_lineno - node.lineno + 1 <= 60, f"{module}.{node.name}: {node.end_lineno - node.lineno + 1}"


FMU_SRC = Path(__file__).resolve().parent.parent / "fmu_src"
C_SOURCES = sorted(FMU_SRC.rglob("*.[ch]"))


def _c_code(line: str, in_comment: bool) -> tuple[str, bool]:
    """A C line without its comments and the contents of its string and character literals."""
    code = ""
    while line:
        if in_comment:
            end = line.find("*/")
            in_comment, line = end < 0, "" if end < 0 else line[end + 2:]
            continue
        head, _, tail = line.partition("/*")
        code += re.sub(r"//.*", "", re.sub(r"'(\\.|[^'\\])*'|\"(\\.|[^\"\\])*\"", '""', head))
        in_comment, line = bool(_), tail
    return code, in_comment


def c_functions(text: str) -> dict[str, int]:
    """Each function defined in a C source, by name, with its length in lines from the first line
    of its signature to its closing brace (a macro's body, a struct or an initialiser is none)."""
    lines, found, depth, start, in_comment, current = text.splitlines(), {}, 0, 0, False, None
    for i, line in enumerate(lines):
        code, in_comment = _c_code(line, in_comment)
        if code.lstrip().startswith("#") or lines[i - 1].rstrip().endswith("\\"):
            continue
        if depth == 0 and code.strip() and not code[0].isspace() and code.strip() not in "{}":
            start = i  # a declaration starts at the left margin
        opened = depth == 0 and "{" in code
        depth += code.count("{") - code.count("}")
        if opened:
            signature = " ".join(lines[start:i + 1]).split("{")[0]
            match = re.search(r"(\w+)\s*\([^()]*(\([^()]*\)[^()]*)*\)\s*$", signature)
            current = match[1] if match and "=" not in signature.split("(")[0] else None
            if current and depth == 0:  # a one-line function
                found[current], current = 1, None
        elif depth == 0 and current:
            found[current], current = i - start + 1, None
    return found


def test_the_c_function_finder_finds_the_functions():
    controller = c_functions((FMU_SRC / "controller" / "controller.c").read_text())
    assert {"take_sample", "model_do_step", "larger", "fuzzy_output", "allocate_buffers"} <= set(controller)
    assert controller["larger"] == 1 and 10 < controller["take_sample"] < 60
    assert c_functions("static int f(int a,\n          int b) {\n    return a;\n}\n") == {"f": 4}
    assert c_functions("static const int t[2] = {\n 1, 2 };\nstruct s {\n int a;\n};\n") == {}


@pytest.mark.parametrize("path", C_SOURCES, ids=lambda p: p.name)
def test_no_c_function_over_60_lines(path):
    for name, length in c_functions(path.read_text()).items():
        assert length <= 60, f"{path.name}: {name} is {length} lines"
