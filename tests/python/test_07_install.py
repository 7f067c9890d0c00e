"""`cmake --install` puts a package Debian's /usr/bin/python3 imports, with
an RPATH to the installed libtoonkit and its plugins."""

import os
import pathlib
import re
import subprocess

import pytest

BUILD_DIR = os.environ.get("TOONKIT_BUILD_DIR")
pytestmark = pytest.mark.skipif(not BUILD_DIR, reason="TOONKIT_BUILD_DIR names the build tree (set by ctest)")


def cache_value(name):
    text = (pathlib.Path(BUILD_DIR) / "CMakeCache.txt").read_text()
    return re.search(rf"^{name}:[A-Z]+=(.*)$", text, re.M).group(1)


def test01_default_destination_is_on_the_interpreters_path():
    prefix = cache_value("CMAKE_INSTALL_PREFIX")
    package_dir = os.path.join(prefix, cache_value("TOONKIT_PYTHON_INSTALL_DIR"))
    path = subprocess.run(["/usr/bin/python3", "-c", "import sys; print('\\n'.join(sys.path))"],
                          capture_output=True, text=True, check=True, env={}).stdout.split()
    assert package_dir in path


def test02_installed_package_imports_and_renders(tmp_path):
    prefix = tmp_path / "prefix"
    subprocess.run(["cmake", "--install", BUILD_DIR, "--prefix", str(prefix)], check=True, capture_output=True)
    package_dir = prefix / cache_value("TOONKIT_PYTHON_INSTALL_DIR")
    module = next((package_dir / "toonkit").glob("_toonkit*.so"))
    # The type stubs and the PEP 561 marker go with the code.
    for name in ("py.typed", "__init__.pyi", "_toonkit.pyi"):
        assert (package_dir / "toonkit" / name).is_file(), name
    runpath = subprocess.run(["readelf", "-d", str(module)], capture_output=True, text=True, check=True).stdout
    assert "$ORIGIN/" in runpath
    script = (
        "import toonkit\n"
        "print(toonkit.__file__)\n"
        "print(toonkit.plugin('flat').path)\n"
        "s = toonkit.Style({'shader': {'plugin': 'flat'}, 'edges': [{'plugin': 'sobel'}]})\n"
        "print(toonkit.render(toonkit.Scene.teapot(4), s, width=32, height=24).image.shape)\n"
    )
    # A clean environment, run away from the build tree: only the install is found.
    done = subprocess.run(["/usr/bin/python3", "-c", script], cwd=tmp_path, capture_output=True, text=True,
                          env={"PYTHONPATH": str(package_dir), "TOONKIT_PLUGIN_PATH": ""})
    assert done.returncode == 0, done.stderr
    file, plugin, shape = done.stdout.split("\n")[:3]
    assert file.startswith(str(package_dir))
    assert plugin.startswith(str(prefix)) and "/toonkit/plugins/toonkit_flat.so" in plugin
    assert shape == "(24, 32, 4)"


def test03_an_install_from_a_read_only_build_tree_succeeds(tmp_path):
    # Issue 28: `cmake --install` wrote install_manifest.txt into the build
    # tree, so an install to a prefix failed at its very end from a tree it
    # may only read. Run as nobody, for whom this (root's) build tree is
    # read-only, into a prefix nobody may write.
    import shutil
    import stat
    import tempfile
    if os.geteuid() != 0 or not shutil.which("setpriv"):
        pytest.skip("needs root and setpriv to install as nobody, for whom the build tree is read-only")
    if os.stat(BUILD_DIR).st_mode & stat.S_IWOTH:
        pytest.skip("the build tree is writable by everyone")
    manifest = pathlib.Path(BUILD_DIR) / "install_manifest.txt"
    before = manifest.read_bytes() if manifest.exists() else None
    with tempfile.TemporaryDirectory(dir="/tmp") as top:
        os.chmod(top, 0o755)
        prefix = pathlib.Path(top) / "prefix"
        prefix.mkdir(mode=0o777)
        os.chmod(prefix, 0o777)
        done = subprocess.run(["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups",
                               "cmake", "--install", BUILD_DIR, "--prefix", str(prefix)],
                              capture_output=True, text=True, cwd="/", env={"PATH": os.environ["PATH"]})
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr
        assert f"Not writing {BUILD_DIR}/install_manifest.txt: the build tree is read-only" in done.stdout
        assert (prefix / "bin" / "toonkit").exists()
        assert list((prefix / "lib").rglob("toonkit_flat.so"))
    assert (manifest.read_bytes() if manifest.exists() else None) == before
