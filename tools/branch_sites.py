#!/usr/bin/env python3
"""Count the model-kind branch sites: lines that test which reducer model they hold (issue 19).

A site is a line of code (comments and docstrings excluded) that matches one of ``PATTERNS``: an
``assembly`` / ``profiles`` / ``traces`` value tested against None, an ``isinstance`` against a
geometry, analysis or case type, ``is_assembly_table(...)``, or a ``profile_model`` compared to a
kind (a ``def`` line is not a site). The count is by this regex list (it can miss a branch spelled otherwise and can count a line
that only passes the value on); per file, files with none left out.

Usage: ``python3 tools/branch_sites.py [DIR ...]`` (default ``pipelines``); ``--rev REV`` counts the
files of a git revision instead of the work tree.
"""
from __future__ import annotations

import argparse
import io
import re
import subprocess
import sys
import tokenize
from pathlib import Path

PATTERNS = {
    "assembly is (not) None": re.compile(r"\bassembl\w*\W{0,3}\s+is\s+(?:not\s+)?None"),
    "profiles/traces is (not) None": re.compile(r"\b\w*(?:profiles?|traces?)\W{0,3}\s+is\s+(?:not\s+)?None"),
    "isinstance(model type)": re.compile(
        r"isinstance\([^)]*\b(?:AssemblyGeometry|AssemblyAnalysis|ReducerGeometry|Analysis|AssemblyCase|Case|"
        r"MeasuredProfile|TracedProfile)\b"),
    "is_assembly_table(...)": re.compile(r"\bis_assembly_table\("),
    "profile_model ==": re.compile(r"profile_model\W{0,3}\s*(?:==|!=)"),
}

#: the one dispatch point over the reducer kind (issue 19): its sites are the tests the others ask it for
DISPATCH_POINTS = ("pipelines/model/reducer.py",)


def code_lines(text: str) -> list[tuple[int, str]]:
    """(line number, code) with comments and string-only statements (docstrings) blanked."""
    lines = text.splitlines()
    drop: set[int] = set()
    try:
        prev = None
        for tok in tokenize.generate_tokens(io.StringIO(text).readline):
            if tok.type == tokenize.STRING and prev in (None, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
                                                        tokenize.NL):
                drop.update(range(tok.start[0], tok.end[0] + 1))
            if tok.type not in (tokenize.COMMENT, tokenize.NL):
                prev = tok.type
    except (tokenize.TokenError, IndentationError):
        pass
    out = []
    for i, line in enumerate(lines, 1):
        if i in drop or line.lstrip().startswith("#"):
            continue
        out.append((i, line.split("  #")[0]))
    return out


def count(files: dict[str, str]) -> dict[str, list[tuple[int, str, str]]]:
    sites: dict[str, list[tuple[int, str, str]]] = {}
    for path, text in sorted(files.items()):
        for n, line in code_lines(text):
            if line.lstrip().startswith(("def ", "async def ")):  # a dispatch helper's own definition
                continue
            for name, pat in PATTERNS.items():
                if pat.search(line):
                    sites.setdefault(path, []).append((n, name, line.strip()))
                    break
    return sites


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="*", default=["pipelines"])
    ap.add_argument("--rev", default=None, help="a git revision (default: the work tree)")
    ap.add_argument("-v", "--verbose", action="store_true", help="list every site")
    args = ap.parse_args(argv)
    files: dict[str, str] = {}
    if args.rev:
        names = subprocess.run(["git", "ls-tree", "-r", "--name-only", args.rev, "--", *args.dirs], check=True,
                               capture_output=True, text=True).stdout.split()
        for name in names:
            if name.endswith(".py"):
                files[name] = subprocess.run(["git", "show", f"{args.rev}:{name}"], check=True, capture_output=True,
                                             text=True).stdout
    else:
        for d in args.dirs:  # a folder (every *.py below it) or one file
            for p in ([Path(d)] if Path(d).is_file() else sorted(Path(d).rglob("*.py"))):
                files[str(p)] = p.read_text(encoding="utf-8")
    sites = count(files)
    total = sum(len(v) for v in sites.values())
    print(f"{total} model-kind branch sites in {len(sites)} files ({', '.join(args.dirs)}"
          f"{', ' + args.rev if args.rev else ''})")
    inside = sum(len(v) for k, v in sites.items() if k in DISPATCH_POINTS)
    if inside:
        print(f"  ({total - inside} outside the one dispatch point, {inside} in it: {', '.join(DISPATCH_POINTS)})")
    for path, rows in sorted(sites.items(), key=lambda kv: (-len(kv[1]), kv[0])):
        print(f"  {len(rows):3d}  {path}")
        if args.verbose:
            for n, name, line in rows:
                print(f"         {n:5d}  [{name}] {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
