"""Every C++ source file has its test file (tests/cpp mirrors src/), and every
Python module's layer has its test folder (tests/python mirrors python/ctrkit)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_every_cpp_source_has_its_test_file():
    """src/X.cpp is tested by tests/cpp/X_test.cpp, src/control/X.cpp by tests/cpp/control/X_test.cpp."""
    missing = []
    for src in sorted((ROOT / "src").rglob("*.cpp")):
        rel = src.relative_to(ROOT / "src")
        if not (ROOT / "tests" / "cpp" / rel.parent / f"{src.stem}_test.cpp").is_file():
            missing.append(f"src/{rel}")
    assert missing == [], f"no tests/cpp/..._test.cpp at the mirrored path for {missing}"


def test_every_test_file_is_built():
    cmake = "\n".join(p.read_text() for p in (ROOT / "tests" / "cpp").rglob("CMakeLists.txt"))
    for test in (ROOT / "tests" / "cpp").rglob("*_test.cpp"):
        assert test.stem[: -len("_test")] in cmake or test.name in cmake, f"{test} is not in a CMakeLists.txt"


def test_python_tests_mirror_the_package_layers():
    package = ROOT / "python" / "ctrkit"
    for layer in ("io", "fitting", "control", "protocol", "design", "apps", "cli"):
        assert (package / layer / "__init__.py").is_file()
        assert list((ROOT / "tests" / "python" / layer).glob("test_*.py")), f"tests/python/{layer}/ has no tests"


def test_no_test_asserts_wall_clock_time():
    """Timings are benchmark figures (benchmarks/, docs/performance.md): no test
    compares a time with a number (the machine is shared and loaded)."""
    import re

    timing = r"(microseconds|seconds|_us|_ns|_ms|lateness\w*|elapsed\w*|perf_counter\(\)|duration<[^>]*>\([^)]*\)\.count\(\))"
    compare = re.compile(timing + r"""["'\]\)]*\s*[<>]=?\s*[-+\d.]|[-+\d.]+\s*[<>]=?\s*\S*""" + timing)
    offenders = []
    for path in list((ROOT / "tests").rglob("*.py")) + list((ROOT / "tests").rglob("*.cpp")):
        for k, line in enumerate(path.read_text().splitlines(), 1):
            is_check = line.lstrip().startswith("assert") or re.search(r"\b(EXPECT|ASSERT)_(LT|LE|GT|GE)\b", line)
            if is_check and compare.search(line):
                offenders.append(f"{path.relative_to(ROOT)}:{k}: {line.strip()}")
    assert offenders == []


def test_python_test_files_have_unique_names():
    """pytest imports test files by their base name (no packages here): two
    test_search.py in different folders stop the whole collection."""
    names = {}
    for path in sorted((ROOT / "tests" / "python").rglob("test_*.py")):
        names.setdefault(path.name, []).append(str(path.relative_to(ROOT)))
    assert {n: p for n, p in names.items() if len(p) > 1} == {}
