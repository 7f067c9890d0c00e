"""Shared fixtures of the Python tests.

They run against the built tree: ctest sets PYTHONPATH=<build>/python (where
the build puts the package, extension included), TOONKIT_CLI (the `toonkit`
command of the same build, for "same message as the command line" checks),
TOONKIT_BUILD_DIR, and an empty TOONKIT_PLUGIN_PATH (only the built-in
plugins are seen).
"""

import json
import os
import pathlib
import subprocess

import pytest

import toonkit

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[2]
DATA_DIR = SOURCE_DIR / "tests" / "data"
EXAMPLES_DIR = SOURCE_DIR / "examples"


def _cli_path():
    if os.environ.get("TOONKIT_CLI"):
        return pathlib.Path(os.environ["TOONKIT_CLI"])
    # <build>/python/toonkit/__init__.py -> <build>/bin/toonkit
    return pathlib.Path(toonkit.__file__).resolve().parents[2] / "bin" / "toonkit"


@pytest.fixture(scope="session")
def cli():
    """Runs the `toonkit` command; returns the CompletedProcess (text mode)."""
    path = _cli_path()
    if not path.exists():
        pytest.skip(f"no toonkit command at {path} (set TOONKIT_CLI)")

    def run(*args, check=False):
        return subprocess.run([str(path), *map(str, args)], capture_output=True, text=True, check=check)

    return run


def cli_error(completed):
    """The message of a failed command, without the "toonkit: " prefix the CLI adds."""
    assert completed.returncode == 1, completed.stderr
    text = completed.stderr.rstrip("\n")
    assert text.startswith("toonkit: "), text
    return text[len("toonkit: "):]


@pytest.fixture
def teapot():
    return toonkit.Scene.teapot()


@pytest.fixture(scope="session")
def default_style():
    return toonkit.Style()


def write_json(path, obj):
    path.write_text(json.dumps(obj))
    return path
