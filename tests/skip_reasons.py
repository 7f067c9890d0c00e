"""Prints why each test of the last ctest run skipped.

ctest reports a skipped test as "Skipped" and keeps the test's own output,
where the reason is, to itself (LastTest.log); pytest, run as one ctest test
(python_tests), passes whatever its tests skipped. ctest runs this after
every run (CTEST_CUSTOM_POST_TEST, in <build>/CTestCustom.cmake, written by
tests/CMakeLists.txt), so the reasons end the output:

    Skipped, and why:
      ObjectLinesReference.test04_scanned_meshes: reference/meshes not fetched (reference/fetch_meshes.sh)
      python_tests: tests/python/test_10_shots.py:151: ffmpeg is not installed (...)

    /usr/bin/python3 tests/skip_reasons.py <build>/Testing/Temporary/LastTest.log
"""

import re
import sys

TEST_START = re.compile(r"^\d+/\d+ Testing: (.+)$", re.M)
PYTEST_SKIP = re.compile(r"^SKIPPED \[\d+\] (.+)$", re.M)


def gtest_reasons(output):
    """The message of each GTEST_SKIP() << "...": the lines after "<file>:<line>: Skipped"."""
    reasons, lines = [], output.splitlines()
    for i, line in enumerate(lines):
        if re.search(r":\d+: Skipped$", line):
            message = []
            for follower in lines[i + 1:]:
                if not follower.strip() or follower.startswith("[  SKIPPED ]"):
                    break
                message.append(follower.strip())
            reasons.append(" ".join(message) or "(no reason given)")
    return reasons


def skip_reasons(log):
    """[(test name, reason)] of every skip in a LastTest.log."""
    found = []
    starts = list(TEST_START.finditer(log))
    for k, start in enumerate(starts):
        block = log[start.end():starts[k + 1].start() if k + 1 < len(starts) else len(log)]
        name = start.group(1).strip()
        output = block.split("<end of output>")[0]
        skipped = "Skip regular expression found in output" in block or "\nTest Skipped" in block
        if skipped:
            found += [(name, reason) for reason in gtest_reasons(output) or ["(no reason given)"]]
        found += [(name, reason) for reason in PYTEST_SKIP.findall(output)]
    return found


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    try:
        with open(sys.argv[1], encoding="utf-8", errors="replace") as f:
            log = f.read()
    except FileNotFoundError:
        return  # no test ran
    found = skip_reasons(log)
    if found:
        print("Skipped, and why:")
        for name, reason in found:
            print(f"  {name}: {reason}")


if __name__ == "__main__":
    main()
