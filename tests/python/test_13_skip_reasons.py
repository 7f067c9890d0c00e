"""A skipped test says why: tests/skip_reasons.py, which ctest runs after every
run, finds each skip's reason in the tests' output (GoogleTest's GTEST_SKIP()
message, pytest's -rs summary) and prints it."""

import os
import pathlib
import subprocess
import sys

import pytest

from conftest import SOURCE_DIR

SCRIPT = SOURCE_DIR / "tests" / "skip_reasons.py"

LOG = """\
133/391 Testing: ObjectLinesReference.test04_scanned_meshes
133/391 Test: ObjectLinesReference.test04_scanned_meshes
Output:
----------------------------------------------------------
[ RUN      ] ObjectLinesReference.test04_scanned_meshes
../tests/cpp/lines/test_object_lines_reference.cpp:435: Skipped
reference/meshes not fetched (reference/fetch_meshes.sh)
[  SKIPPED ] ObjectLinesReference.test04_scanned_meshes (0 ms)
<end of output>
Test time =   0.04 sec
----------------------------------------------------------
Test Pass Reason:
Skip regular expression found in output. Regex=[\\[  SKIPPED \\]]
----------------------------------------------------------

134/391 Testing: Raster.test12_avx512_passes_give_the_portable_bits
134/391 Test: Raster.test12_avx512_passes_give_the_portable_bits
Output:
----------------------------------------------------------
[ RUN      ] Raster.test12_avx512_passes_give_the_portable_bits
[       OK ] Raster.test12_avx512_passes_give_the_portable_bits (3 ms)
<end of output>
Test time =   0.01 sec
----------------------------------------------------------
Test Passed.
----------------------------------------------------------

27/391 Testing: python_tests
27/391 Test: python_tests
Output:
----------------------------------------------------------
...s.....
=========================== short test summary info ============================
SKIPPED [1] ../tests/python/test_10_shots.py:151: ffmpeg is not installed (scripts/setup.sh --references installs it)
180 passed, 1 skipped in 30.12s
<end of output>
Test time =  30.20 sec
----------------------------------------------------------
Test Passed.
"""


def run(log_path):
    return subprocess.run([sys.executable, str(SCRIPT), str(log_path)], capture_output=True, text=True, check=True)


def test01_every_skip_is_listed_with_its_reason(tmp_path):
    (tmp_path / "LastTest.log").write_text(LOG)
    assert run(tmp_path / "LastTest.log").stdout.splitlines() == [
        "Skipped, and why:",
        "  ObjectLinesReference.test04_scanned_meshes: reference/meshes not fetched (reference/fetch_meshes.sh)",
        "  python_tests: ../tests/python/test_10_shots.py:151: ffmpeg is not installed "
        "(scripts/setup.sh --references installs it)",
    ]


def test02_nothing_skipped_prints_nothing(tmp_path):
    passed = "134/391" + LOG.split("134/391", 1)[1].split("27/391 Testing")[0]  # the AVX-512 test, which ran
    assert passed.startswith("134/391 Testing: Raster.") and "Test Passed." in passed
    (tmp_path / "LastTest.log").write_text(passed)
    assert run(tmp_path / "LastTest.log").stdout == ""
    assert run(tmp_path / "no_such.log").stdout == ""


@pytest.mark.skipif(not os.environ.get("TOONKIT_BUILD_DIR"), reason="TOONKIT_BUILD_DIR names the build tree (set by ctest)")
def test03_ctest_runs_it_after_every_run():
    custom = (pathlib.Path(os.environ["TOONKIT_BUILD_DIR"]) / "CTestCustom.cmake").read_text()
    assert "CTEST_CUSTOM_POST_TEST" in custom and str(SCRIPT) in custom


def test04_pytest_under_ctest_lists_its_skips():
    cmake = (SOURCE_DIR / "tests" / "CMakeLists.txt").read_text()
    assert "-m pytest -q -rs " in cmake
