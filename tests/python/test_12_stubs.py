"""The type stubs (python/toonkit/__init__.pyi, _toonkit.pyi, distributed.pyi) held against the
module: Debian's stubtest for the names both ways and the signatures of the
Python-side functions, and, for the compiled functions, whose signatures
stubtest cannot read (pybind11 gives none to inspect), their parameters
against the ones pybind11 writes on each docstring's first line. mypy then
reads the package through its py.typed marker."""

import ast
import importlib.util
import inspect
import math
import os
import pathlib
import re
import subprocess
import sys

import pytest

import toonkit
from toonkit import _toonkit

PACKAGE_DIR = pathlib.Path(toonkit.__file__).parent
needs_mypy = pytest.mark.skipif(importlib.util.find_spec("mypy") is None,
                                reason="Debian's mypy is not installed (scripts/setup.sh installs it)")


def run_mypy_tool(args, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(PACKAGE_DIR.parent), MYPY_CACHE_DIR=str(tmp_path / "mypy_cache"))
    return subprocess.run([sys.executable, "-m", *args], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)


def stubtest_errors(output):
    """stubtest's report as (headline, block) pairs, one per error."""
    blocks = re.split(r"\n(?=error: )", output.strip())
    return [(b.splitlines()[0], b) for b in blocks if b.startswith("error: ")]


def is_pybind11_artifact(headline, block):
    """What stubtest says of every pybind11 class, which no stub can change:
    its metaclass is pybind11_type, and a class bound without a constructor
    (Camera, Scene: made by the library, not by calling them) has
    pybind11_object's __init__(self, /, *args, **kwargs), which raises."""
    if headline.endswith("is inconsistent, metaclass differs"):
        return "pybind11_builtins.pybind11_type" in block
    m = re.match(r"error: ([\w.]+)\.(\w+)\.__init__ is inconsistent, stub does not have \*args argument", headline)
    if m:
        # pybind11's slot that raises "No constructor defined!", not a bound constructor
        init = vars(getattr(_toonkit, m.group(2))).get("__init__")
        return type(init).__name__ == "wrapper_descriptor" and "def (self, /, *args, **kwargs)" in block
    return False


@needs_mypy
def test01_stubtest_finds_every_name_both_ways(tmp_path):
    done = run_mypy_tool(["mypy.stubtest", "toonkit"], tmp_path)
    # toonkit, toonkit._toonkit and toonkit.distributed (issue 25)
    assert "checked 3 modules" in done.stdout or "Success" in done.stdout, done.stdout + done.stderr
    errors = [block for headline, block in stubtest_errors(done.stdout) if not is_pybind11_artifact(headline, block)]
    assert not errors, "\n\n".join(errors)


# -- the compiled functions' parameters -------------------------------------

def split_top_level(text):
    """Splits "a: int = 1, b: x[1, 2] = f(3, 4)" at the commas outside brackets and quotes."""
    parts, depth, quote, start = [], 0, None, 0
    for i, c in enumerate(text):
        if quote:
            quote = None if c == quote else quote
        elif c in "'\"":
            quote = c
        elif c in "([{":
            depth += 1
        elif c in ")]}":
            depth -= 1
        elif c == "," and depth == 0:
            parts.append(text[start:i].strip())
            start = i + 1
    if text[start:].strip():
        parts.append(text[start:].strip())
    return parts


def pybind11_parameters(obj, name):
    """[(name, default text or None)] from pybind11's signature line "name(a: T, b: T = d) -> R"."""
    first = (obj.__doc__ or "").splitlines()[0]
    assert first.startswith(name + "("), f"{name}: no pybind11 signature in {first!r}"
    inside, depth = first[len(name) + 1:], 1
    for i, c in enumerate(inside):
        depth += {"(": 1, ")": -1}.get(c, 0)
        if depth == 0:
            inside = inside[:i]
            break
    out = []
    for part in split_top_level(inside):
        head, _, default = part.partition(" = ")
        out.append((head.split(":")[0].strip(), default or None))
    return out


def stub_functions(path):
    """{qualified name: ast function} of a stub file, properties left out."""
    tree = ast.parse(path.read_text())
    out = {}

    def visit(body, prefix):
        for node in body:
            if isinstance(node, ast.ClassDef):
                visit(node.body, prefix + node.name + ".")
            elif isinstance(node, ast.FunctionDef):
                decorators = {ast.unparse(d) for d in node.decorator_list}
                if not any(d == "property" or d.endswith(".setter") for d in decorators):
                    out[prefix + node.name] = node
    visit(tree.body, "")
    return out


def stub_parameters(fn):
    args = fn.args.args
    defaults = [None] * (len(args) - len(fn.args.defaults)) + fn.args.defaults
    return [(a.arg, d) for a, d in zip(args, defaults)]


def compiled_callables():
    """(qualified name, object) of every function and method the extension binds."""
    for name, obj in vars(_toonkit).items():
        if inspect.isbuiltin(obj):
            yield name, obj
        elif isinstance(obj, type) and not issubclass(obj, BaseException):
            for member, value in vars(obj).items():
                if isinstance(value, staticmethod):
                    yield f"{name}.{member}", value.__func__
                elif type(value).__name__ == "instancemethod" and member != "__repr__":
                    yield f"{name}.{member}", value


def same_default(stub, runtime):
    if isinstance(stub, ast.Constant) and stub.value is Ellipsis:
        return True  # an array default, written `...` in the stub
    value = ast.literal_eval(stub)
    if isinstance(value, float):
        return math.isclose(value, float(runtime), rel_tol=1e-6)  # pybind11 prints float32 defaults in full
    return value == ast.literal_eval(runtime)


def test02_every_compiled_function_has_the_stubs_parameters():
    stubs = stub_functions(PACKAGE_DIR / "_toonkit.pyi")
    checked = 0
    for qualified, obj in compiled_callables():
        assert qualified in stubs, f"{qualified}: no stub"
        runtime = pybind11_parameters(obj, qualified.split(".")[-1])
        stub = stub_parameters(stubs[qualified])
        if "." in qualified and not isinstance(inspect.getattr_static(getattr(_toonkit, qualified.split(".")[0]),
                                                                      qualified.split(".")[1]), staticmethod):
            assert stub[0][0] == "self" and runtime[0][0] == "self", qualified
        assert [n for n, _ in stub] == [n for n, _ in runtime], qualified
        for (name, stub_default), (_, runtime_default) in zip(stub, runtime):
            assert (stub_default is None) == (runtime_default is None), f"{qualified}: {name}'s default"
            if stub_default is not None:
                assert same_default(stub_default, runtime_default), (qualified, name, runtime_default)
        checked += 1
    assert checked >= 30  # the functions and the methods of every class


def test03_the_package_installs_its_stubs_next_to_the_code():
    assert (PACKAGE_DIR / "py.typed").exists()
    assert (PACKAGE_DIR / "__init__.pyi").exists() and (PACKAGE_DIR / "_toonkit.pyi").exists()


@needs_mypy
def test04_mypy_reads_the_package_through_py_typed(tmp_path):
    script = tmp_path / "use.py"
    script.write_text(
        "import numpy as np\n"
        "import toonkit\n"
        "scene = toonkit.Scene.teapot(4)\n"
        "cam = scene.cameras[0]\n"
        "cam.position = cam.position * 1.3\n"
        "frame = toonkit.render(scene, {'shader': {'plugin': 'flat'}}, width=32, height=24)\n"
        "pixels: np.ndarray = frame.to_srgb8()\n"
        "info: toonkit.PluginInfo = toonkit.plugin('sobel')\n"
        "size: str = info.parameter('size').type\n"
        "reveal_type(frame.stats)\n"
        "width: str = frame.width  # wrong on purpose: mypy must know Frame.width is an int\n")
    done = run_mypy_tool(["mypy", "--no-error-summary", str(script)], tmp_path)
    lines = done.stdout.splitlines()
    assert any('Revealed type is "builtins.dict[builtins.str, Any]"' in line for line in lines), done.stdout
    errors = [line for line in lines if ": error:" in line]
    assert len(errors) == 1 and "use.py:11:" in errors[0] and '"int"' in errors[0], done.stdout
