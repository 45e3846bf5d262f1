#!/usr/bin/env python3
"""The layering of src/sextant against the floor table of docs/developing.md.

The table ("## The layers") lists the folders floor by floor, one row a floor; a row may
name several folders (peers). A file may include headers of its own folder and of
folders on floors above its own, never of a folder below or beside it (a peer), so no
include runs back up and the folders have no cycle. Every folder of src/sextant must be
in the table.

  check_layering.py [--root REPO]   check the tree (exit 1 naming every offending include)
  check_layering.py --self-test     show that the check fails on a back include, a peer
                                    include and a folder missing from the table
"""
import argparse
import os
import re
import sys
import tempfile

INCLUDE = re.compile(r'^\s*#\s*include\s*"sextant/([A-Za-z0-9_]+)/[^"]+"', re.M)


def read_floors(doc_path):
    """Folder -> floor index, from the first table under '## The layers'."""
    text = open(doc_path, encoding="utf-8").read()
    start = text.find("## The layers")
    if start < 0:
        raise SystemExit(f"{doc_path}: no '## The layers' section")
    section = text[start:]
    nxt = section.find("\n## ", 3)
    if nxt > 0:
        section = section[:nxt]
    floors = {}
    floor = 0
    for line in section.splitlines():
        if not line.startswith("|") or set(line) <= set("|- "):
            continue
        first_cell = line.split("|")[1]
        names = re.findall(r"`([A-Za-z0-9_]+)/`", first_cell)
        if not names:
            continue  # the header row
        for n in names:
            if n in floors:
                raise SystemExit(f"{doc_path}: folder {n}/ is on two floors")
            floors[n] = floor
        floor += 1
    if not floors:
        raise SystemExit(f"{doc_path}: the layer table lists no folder")
    return floors


def check(src, floors):
    """The problems found (a list of lines)."""
    problems = []
    folders = sorted(d for d in os.listdir(src) if os.path.isdir(os.path.join(src, d)))
    for d in folders:
        if d not in floors:
            problems.append(f"{d}/: a folder of src/sextant missing from the layer table")
    for d in folders:
        for dirpath, _, files in os.walk(os.path.join(src, d)):
            for f in sorted(files):
                if not f.endswith((".hpp", ".cpp", ".h")):
                    continue
                path = os.path.join(dirpath, f)
                text = open(path, encoding="utf-8").read()
                for m in INCLUDE.finditer(text):
                    to = m.group(1)
                    line = text.count("\n", 0, m.start()) + 1
                    rel = os.path.relpath(path, os.path.dirname(os.path.dirname(src)))
                    if to == d:
                        continue
                    if to not in floors:
                        problems.append(f"{rel}:{line}: includes {to}/, which is not in the layer table")
                    elif d in floors and floors[to] >= floors[d]:
                        how = "beside it (same floor)" if floors[to] == floors[d] else "below it"
                        problems.append(f"{rel}:{line}: {d}/ includes {to}/, a floor {how}")
    return problems


def run(root):
    floors = read_floors(os.path.join(root, "docs", "developing.md"))
    problems = check(os.path.join(root, "src", "sextant"), floors)
    for p in problems:
        print(p)
    n = sum(len(fs) for _, _, fs in os.walk(os.path.join(root, "src", "sextant")))
    print(f"layering: {len(floors)} folders on their floors, {n} files read, {len(problems)} problem(s)")
    return 1 if problems else 0


def self_test():
    table = "## The layers\n\n| folder | what |\n|---|---|\n| `core/` | a |\n| `mid/`, `side/` | b |\n| `top/` | c |\n\n## Next\n"

    scratch = tempfile.TemporaryDirectory(prefix="layering-")

    def tree(files, doc=table):
        root = tempfile.mkdtemp(dir=scratch.name)
        os.makedirs(os.path.join(root, "docs"))
        open(os.path.join(root, "docs", "developing.md"), "w").write(doc)
        for rel, text in files.items():
            p = os.path.join(root, "src", "sextant", rel)
            os.makedirs(os.path.dirname(p), exist_ok=True)
            open(p, "w").write(text)
        return root

    clean = {"core/a.hpp": "", "mid/b.hpp": '#include "sextant/core/a.hpp"\n',
             "side/c.hpp": '#include "sextant/core/a.hpp"\n',
             "top/d.cpp": '#include "sextant/mid/b.hpp"\n#include "sextant/side/c.hpp"\n'}
    cases = [
        ("a clean tree", clean, 0),
        ("an include that runs back up", dict(clean, **{"core/e.hpp": '#include "sextant/top/d.hpp"\n'}), 1),
        ("an include of a peer", dict(clean, **{"mid/f.cpp": '#include "sextant/side/c.hpp"\n'}), 1),
        ("a folder missing from the table", dict(clean, **{"new/g.hpp": ""}), 1),
    ]
    failed = 0
    for what, files, want in cases:
        got = run(tree(files))
        ok = got == want
        failed += not ok
        print(f"self-test: {what}: exit {got}, expected {want}: {'ok' if ok else 'WRONG'}")
    scratch.cleanup()
    return 1 if failed else 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    ap.add_argument("--self-test", action="store_true")
    a = ap.parse_args()
    sys.exit(self_test() if a.self_test else run(os.path.abspath(a.root)))
