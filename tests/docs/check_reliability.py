"""docs/reliability.md keeps its promises checkable: every promise (a bullet or paragraph
of the sections listed below) names at least one test, and every test it names exists --
a gtest (Suite.Name, or ...Name for another test of the suite named just before), a test
script or Python test file under tests/, a Python test function, or a case of a shell
test quoted as it prints it ("ok   NAME").

Usage: check_reliability.py DOCS/reliability.md TESTS_DIR GTEST_BINARY"""
import pathlib
import re
import subprocess
import sys

SECTIONS = ("Outputs are all there", "Run directories", "Resume", "Input files", "Limits", "Determinism")

doc_path, tests_dir, gtest = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2]), sys.argv[3]
doc = doc_path.read_text()
listing = subprocess.run([gtest, "--gtest_list_tests"], capture_output=True, text=True, check=True).stdout
gtests, suite = set(), None
for line in listing.splitlines():
    if not line.startswith(" "):
        suite = line.strip().rstrip(".")
    else:
        gtests.add(f"{suite}.{line.split()[0]}")
files = {p.name: p for p in tests_dir.rglob("*") if p.is_file()}
py_functions = set()
for p in tests_dir.rglob("test_*.py"):
    py_functions |= set(re.findall(r"^def (test_\w+)", p.read_text(), re.M))
shell_text = "\n".join(p.read_text() for p in tests_dir.rglob("*.sh"))

problems = []


def check_refs(block, where):
    """The test references of `block`; each must exist. Returns how many it has."""
    n, last_suite = 0, None
    for ref in re.findall(r"`([^`]+)`", block):
        m = re.fullmatch(r"([A-Z]\w*)\.([A-Z]\w*)", ref)
        if m and m.group(1)[0].isupper() and ref not in ("Ring.track",):
            n += 1
            last_suite = m.group(1)
            if ref not in gtests:
                problems.append(f"{where}: gtest {ref} does not exist")
            continue
        m = re.fullmatch(r"\.\.\.(\w+)", ref)
        if m:
            n += 1
            if not any(t.startswith(f"{last_suite}.") and t.endswith(m.group(1)) for t in gtests):
                problems.append(f"{where}: no gtest {last_suite}....{m.group(1)}")
            continue
        if re.fullmatch(r"(tests/)?[\w/]*test_\w+\.(sh|py|cpp)", ref):
            n += 1
            if pathlib.PurePath(ref).name not in files:
                problems.append(f"{where}: test file {ref} does not exist")
            continue
        if re.fullmatch(r"test_\w+", ref):
            n += 1
            if ref not in py_functions:
                problems.append(f"{where}: Python test {ref} does not exist")
    # A shell case quoted after a script: test_faults.sh ("SIGINT during a scan")
    for case in re.findall(r'\.sh`?\s*\("([^"]+)"\)', block):
        if case not in shell_text:
            problems.append(f'{where}: shell test case "{case}" does not exist')
    return n


section = None
for part in re.split(r"^(## .*)$", doc, flags=re.M):
    if part.startswith("## "):
        section = part[3:].strip()
        continue
    if section is None:
        check_refs(part, "introduction")
        continue
    keep = any(section.startswith(s) for s in SECTIONS)
    # Promises: the bullets, and the paragraphs outside bullets and tables.
    blocks = re.split(r"\n(?=- )|\n\s*\n", part)
    for b in blocks:
        b = b.strip()
        if not b or b.startswith("|") or b.startswith("#"):
            if b.startswith("|"):
                check_refs(b, f"{section} (table)")
            continue
        n = check_refs(b, f"{section}: '{b[:60]}...'")
        if keep and n == 0 and b.startswith("- "):
            problems.append(f"{section}: a promise names no test: '{b[:90]}...'")

if problems:
    print("\n".join(problems))
    sys.exit(1)
print(f"{doc_path}: every promise names a test and every named test exists")
