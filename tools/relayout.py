#!/usr/bin/env python3
"""Move the loose modules of ``pipelines/`` into one folder per layer and rewrite every reference.

Issue 19, point 6. The layers, top to bottom (each may import only the layers below it; ``|`` are
independent siblings; checked by the ``layers`` contract that this script keeps in pyproject.toml)::

    cli                      the typer app (pipelines.cli, the [project.scripts] entry point, stays)
    commands                 one module per command: parse options, print, exit codes
    flows                    pipelines of jobs and views (the nightly)
    views                    what a person reads: report pages, plots, charts, diagnoses, tables, exports
    jobs                     work that writes lake runs: evaluate, sample, ingest, optimize, sensitivity, ...
    lake | executor          the parquet lake and its SQL runner | where batch work runs
    settings                 the TOML configuration (sections, config)
    model | support          the domain rules every layer shares (Monte Carlo draws, failure rule,
                             Clopper-Pearson bounds, assembly read-backs) | JSON, progress, output files, HTML

The mapping (``MOVES``, old dotted name -> new) was decided from the import graph: a module sits in the
lowest layer that can hold it (``guards`` imports the lake, so it is a job's helper, not a setting;
``html_page`` and ``outputs`` are used by the ``eol`` job, so they are support; ``reliability.bounds``
is the Clopper-Pearson bound the SQL runner needs, so it is model, below the lake).

Stdlib only, idempotent: it works by name, never by line number, so it can be rerun on a tree with new
edits and new imports of the old names (another branch's). Steps:

1. ``git mv`` every file of a mapped module or package to its new path (plain rename if untracked);
   create the layer packages' ``__init__.py``;
2. rewrite every text file of the tree (``git ls-files -co --exclude-standard``):
   ``from X import Y`` / relative imports (re-resolved from the file's old place, re-expressed from its
   new place, split when the names now live in different packages), and everywhere else (``import``
   lines, monkeypatch / importlib strings, docstrings, docs, pyproject, .ci/run, benchmarks) every
   dotted name ``pipelines.a.b`` and path ``pipelines/a/b.py`` by the longest mapped prefix;
   ``Path(__file__)...parents[k]`` of a moved file by its change of depth;
3. keep the ``layers`` contract of ``pyproject.toml`` equal to ``LAYERS``;
4. print a summary; warn of loose modules of ``pipelines/`` that no layer holds.

Usage: ``python3 tools/relayout.py [--check] [--root DIR]``; ``--check`` prints what it would do and
exits 1 if anything is left to do (0 when the tree is already laid out).
"""
from __future__ import annotations

import argparse
import ast
import os
import re
import subprocess
import sys
from pathlib import Path

#: old dotted module or package -> new dotted name (the longest matching prefix wins)
MOVES: dict[str, str] = {
    # settings: the TOML configuration
    "pipelines.config": "pipelines.settings.config",
    "pipelines.sections": "pipelines.settings.sections",
    # model: domain rules shared by every layer (no import of lake, executor or settings)
    "pipelines.sampling": "pipelines.model.sampling",
    "pipelines.assembly_sampling": "pipelines.model.assembly_sampling",
    "pipelines.assembly_errors": "pipelines.model.assembly_errors",
    "pipelines.assembly_limits": "pipelines.model.assembly_limits",
    "pipelines.failure": "pipelines.model.failure",
    "pipelines.measured_eval": "pipelines.model.measured_eval",
    "pipelines.reliability.bounds": "pipelines.model.bounds",
    # support: no domain, no pipelines import
    "pipelines.jsonable": "pipelines.support.jsonable",
    "pipelines.progress": "pipelines.support.progress",
    "pipelines.outputs": "pipelines.support.outputs",
    "pipelines.html_page": "pipelines.support.html_page",
    # lake: the SQL runner beside the tables it reads
    "pipelines.queries": "pipelines.lake.queries",
    "pipelines.query_extras": "pipelines.lake.query_extras",
    # jobs: work that reads and writes lake runs
    "pipelines.evaluate": "pipelines.jobs.evaluate",
    "pipelines.sample": "pipelines.jobs.sample",
    "pipelines.eol": "pipelines.jobs.eol",
    "pipelines.loaded_mc": "pipelines.jobs.loaded_mc",
    "pipelines.form_deviation": "pipelines.jobs.form_deviation",
    "pipelines.guards": "pipelines.jobs.guards",
    "pipelines.ingest": "pipelines.jobs.ingest",
    "pipelines.optimize": "pipelines.jobs.optimize",
    "pipelines.sensitivity": "pipelines.jobs.sensitivity",
    "pipelines.reliability": "pipelines.jobs.reliability",
    # views: what a person reads
    "pipelines.report": "pipelines.views.report",
    "pipelines.report_index": "pipelines.views.report_index",
    "pipelines.report_recommendation": "pipelines.views.report_recommendation",
    "pipelines.report_verdict": "pipelines.views.report_verdict",
    "pipelines.plots": "pipelines.views.plots",
    "pipelines.measured_plots": "pipelines.views.measured_plots",
    "pipelines.control_chart": "pipelines.views.control_chart",
    "pipelines.diagnose": "pipelines.views.diagnose",
    "pipelines.reducer_story": "pipelines.views.reducer_story",
    "pipelines.table_text": "pipelines.views.table_text",
    "pipelines.export": "pipelines.views.export",
    "pipelines.query_causes": "pipelines.views.query_causes",
    "pipelines.loaded_output": "pipelines.views.loaded_output",
    "pipelines.sensitivity.plots": "pipelines.views.sensitivity_plots",
    "pipelines.sensitivity.report": "pipelines.views.sensitivity_report",
    "pipelines.ingest.plot": "pipelines.views.inspection_plot",
    # flows: jobs and views in sequence
    "pipelines.nightly": "pipelines.flows.nightly",
}

#: the layer packages this script creates, with their docstrings
PACKAGES: dict[str, str] = {
    "pipelines.flows": "Pipelines of jobs and views in sequence (the nightly): above the views, below the commands.",
    "pipelines.views": ("What a person reads: report pages, plots, control charts, diagnoses, tables and exports.\n\n"
                        "Views read lake runs (and may call the jobs' readers); no job imports a view."),
    "pipelines.jobs": ("Work that reads and writes lake runs: evaluate, sample, ingest, optimize, sensitivity,\n"
                       "reliability, eol, the loaded Monte Carlo; callable without the CLI."),
    "pipelines.settings": ("The TOML configuration: every section declared once (``sections``), loaded and merged\n"
                           "with the command line (``config``)."),
    "pipelines.model": ("The domain rules every layer shares: Monte Carlo draws of the manufacturing errors, the\n"
                        "failure rule, Clopper-Pearson bounds, errors and limits read back from an assembly, the\n"
                        "evaluation of traced disks. Imports only the engine (and support)."),
    "pipelines.support": "Helpers with no domain: JSON nulls, progress, output files written whole, the HTML page.",
}

#: the import-linter ``layers`` contract inside ``pipelines`` (top to bottom), kept in pyproject.toml
LAYERS = ["cli", "commands", "flows", "views", "jobs", "lake | executor", "settings", "model | support"]
CONTRACT_NAME = "layers inside pipelines: cli -> commands -> flows -> views -> jobs -> lake | executor -> settings -> model | support"
CONTRACT_MARK = "# relayout: the layers of pipelines (tools/relayout.py writes this contract)"

TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".ini", ".sql", ".yaml", ".yml", ".json", ".sh", ".rst", ""}
SKIP_PREFIXES = (".git/", ".venv/")
#: this script (its mapping names the old modules on purpose)
SELF = "tools/relayout.py"
#: a file holding this line names old modules on purpose (tests of this script): left as it is
KEEP_MARK = "relayout: leave this file as it is"

_DOTTED = re.compile(r"(?<![\w.])pipelines(?:\.\w+)+")
_PATH = re.compile(r"(?<![\w.])pipelines(?:/\w+)+(?:\.py\b|/)?")
_PARENTS = re.compile(r"(Path\(__file__\)(?:\.resolve\(\))?\.parents\[)(\d+)(\])")
_FROM = re.compile(r"from\s+([.\w]+)\s+import\s")


def map_name(name: str) -> str:
    """``name`` under the longest mapped prefix (at a dot), or ``name`` itself."""
    parts = name.split(".")
    for i in range(len(parts), 1, -1):
        new = MOVES.get(".".join(parts[:i]))
        if new is not None:
            return ".".join([new, *parts[i:]])
    return name


def unmap_name(name: str) -> str:
    """The old dotted name of a new one (for relative imports written before the move)."""
    inverse = {v: k for k, v in MOVES.items()}
    parts = name.split(".")
    for i in range(len(parts), 1, -1):
        old = inverse.get(".".join(parts[:i]))
        if old is not None:
            return ".".join([old, *parts[i:]])
    return name


def _check_mapping() -> None:
    for new in list(MOVES.values()) + list(PACKAGES):
        assert map_name(new) == new, f"relayout: {new} would be moved again (not idempotent)"


def module_of(rel: str) -> str | None:
    """Dotted module of a repository path (``pipelines/a/b.py`` -> ``pipelines.a.b``)."""
    if not rel.endswith(".py"):
        return None
    parts = rel[:-3].split("/")
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def path_of(rel: str) -> str:
    """New repository path of a file under a moved module or package (``rel`` itself otherwise)."""
    if not rel.startswith("pipelines/"):
        return rel
    stem, suffix = (rel[:-3], ".py") if rel.endswith(".py") else (rel, "")
    parts = stem.split("/")
    for i in range(len(parts), 1, -1):
        new = MOVES.get(".".join(parts[:i]))
        if new is not None:
            return "/".join([*new.split("."), *parts[i:]]) + suffix
    return rel


def _git(root: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=root, check=True, capture_output=True, text=True).stdout


def tree_files(root: Path) -> list[str]:
    out = _git(root, "ls-files", "-co", "--exclude-standard", "-z")
    return sorted({f for f in out.split("\0") if f and (root / f).is_file()})


def tracked(root: Path) -> set[str]:
    return {f for f in _git(root, "ls-files", "-z").split("\0") if f}


# ----------------------------------------------------------------------------------------- imports

def _package_of(module: str, is_init: bool) -> list[str]:
    return module.split(".") if is_init else module.split(".")[:-1]


def _resolve(pkg: list[str], level: int, module: str | None) -> str | None:
    if level - 1 > len(pkg):
        return None
    base = pkg[: len(pkg) - (level - 1)]
    return ".".join(base + ([module] if module else [])) or None


def _relative(pkg: list[str], target: str) -> tuple[int, str]:
    """(level, module) of ``target`` relative to package ``pkg`` (both inside one top package)."""
    t = target.split(".")
    common = 0
    while common < min(len(pkg), len(t)) and pkg[common] == t[common]:
        common += 1
    return len(pkg) - common + 1, ".".join(t[common:])


def rewrite_python(text: str, old_module: str, new_module: str, is_init: bool, known: set[str]) -> tuple[str, int]:
    """Rewrite the ``from ... import`` statements of one file; returns (text, statements changed).

    ``old_module`` is the file's module before this run's move, ``new_module`` after; ``known`` the old
    and new dotted names of every module of the tree (to tell a submodule from a name in a module).
    """
    try:
        tree = ast.parse(text)
    except SyntaxError:
        return text, 0
    lines = text.splitlines(keepends=True)
    starts = [0]
    for line in lines:
        starts.append(starts[-1] + len(line))
    old_pkg = _package_of(old_module, is_init)
    new_pkg = _package_of(new_module, is_init)
    cur_pkg_alt = _package_of(unmap_name(new_module), is_init)
    edits = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            src = _resolve(old_pkg, node.level, node.module)
            # a relative import written against the old place of a file that has already moved
            if src is not None and src not in known and map_name(src) not in known:
                alt = _resolve(cur_pkg_alt, node.level, node.module)
                if alt is not None and (alt in known or map_name(alt) in known):
                    src = alt
        else:
            src = node.module
        if not src or not (src == "pipelines" or src.startswith("pipelines.")):
            continue
        groups: dict[str, list[tuple[str, str | None]]] = {}
        for alias in node.names:
            full = f"{src}.{alias.name}"
            if alias.name != "*" and full in known and map_name(full) != f"{map_name(src)}.{alias.name}":
                new_full = map_name(full)
                parent, base = new_full.rsplit(".", 1)
                asname = alias.asname if alias.asname else (None if base == alias.name else alias.name)
                groups.setdefault(parent, []).append((base, asname))
            else:
                groups.setdefault(map_name(src), []).append((alias.name, alias.asname))

        def spell(target: str) -> str:
            if node.level:
                level, rest = _relative(new_pkg, target)
                return "." * level + rest
            return target

        start = starts[node.lineno - 1] + node.col_offset
        end = starts[node.end_lineno - 1] + node.end_col_offset
        segment = text[start:end]
        if len(groups) == 1:
            (target, names), = groups.items()
            same_names = [(a.name, a.asname) for a in node.names] == names
            if same_names:
                m = _FROM.match(segment)
                new_spelling = spell(target)
                if m and m.group(1) != new_spelling:
                    edits.append((start + m.start(1), start + m.end(1), new_spelling))
                continue
        indent = " " * node.col_offset
        stmts = []
        for target, names in groups.items():
            listed = ", ".join(n if a is None else f"{n} as {a}" for n, a in names)
            stmts.append(f"from {spell(target)} import {listed}")
        if "#" in segment:
            print(f"  warning: {new_module}: a comment inside an import statement was dropped: {segment!r}")
        edits.append((start, end, ("\n" + indent).join(stmts)))
    for s, e, new in sorted(edits, reverse=True):
        text = text[:s] + new + text[e:]
    return text, len(edits)


def rewrite_names(text: str) -> tuple[str, int]:
    """Every dotted name ``pipelines.a.b`` and path ``pipelines/a/b.py`` by the mapping."""
    count = 0

    def dotted(m: re.Match) -> str:
        nonlocal count
        new = map_name(m.group(0))
        count += new != m.group(0)
        return new

    def path(m: re.Match) -> str:
        nonlocal count
        raw = m.group(0)
        tail = ".py" if raw.endswith(".py") else ("/" if raw.endswith("/") else "")
        body = raw[: len(raw) - len(tail)]
        new = "/".join(map_name(body.replace("/", ".")).split(".")) + tail
        count += new != raw
        return new

    text = _DOTTED.sub(dotted, text)
    text = _PATH.sub(path, text)
    return text, count


def fix_parents(text: str, delta: int) -> tuple[str, int]:
    """``Path(__file__).resolve().parents[k]`` of a file that moved ``delta`` folders deeper."""
    if not delta:
        return text, 0
    n = 0

    def sub(m: re.Match) -> str:
        nonlocal n
        n += 1
        return f"{m.group(1)}{int(m.group(2)) + delta}{m.group(3)}"

    return _PARENTS.sub(sub, text), n


# ----------------------------------------------------------------------------------------- pyproject

def contract_block() -> str:
    layers = "\n".join(f'    "{layer}",' for layer in LAYERS)
    return (f"{CONTRACT_MARK}\n[[tool.importlinter.contracts]]\nname = \"{CONTRACT_NAME}\"\ntype = \"layers\"\n"
            f"containers = [\"pipelines\"]\nlayers = [\n{layers}\n]\nexhaustive = true\n")


def keep_contract(text: str) -> str:
    block = contract_block()
    if CONTRACT_MARK in text:
        head, _, rest = text.partition(CONTRACT_MARK)
        # the block ends at the next blank line (or the end of the file)
        _, sep, tail = rest.partition("\n\n")
        return head + block + (("\n" + tail) if sep else "")
    anchor = "[[tool.importlinter.contracts]]\nname = \"only the command line"
    if anchor in text:
        return text.replace(anchor, block + "\n" + anchor, 1)
    return text.rstrip("\n") + "\n\n" + block


# ----------------------------------------------------------------------------------------- main

def plan_moves(root: Path, files: list[str]) -> list[tuple[str, str]]:
    return [(f, path_of(f)) for f in files if f.startswith("pipelines/") and path_of(f) != f]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="print what would be done; exit 1 if anything is left")
    ap.add_argument("--root", default=None, help="repository root (default: the git top level of the cwd)")
    args = ap.parse_args(argv)
    _check_mapping()
    root = Path(args.root or _git(Path.cwd(), "rev-parse", "--show-toplevel").strip()).resolve()
    files = tree_files(root)
    moves = plan_moves(root, files)
    clashes = [(a, b) for a, b in moves if (root / b).exists()]
    if clashes:
        for a, b in clashes:
            print(f"error: {a}: its new path {b} exists already (move or merge it by hand, then rerun)")
        return 2
    old_of_new = {b: a for a, b in moves}
    final_files = sorted({path_of(f) for f in files})
    new_inits = [m.replace(".", "/") + "/__init__.py" for m in PACKAGES
                 if not (root / (m.replace(".", "/") + "/__init__.py")).exists()]
    known: set[str] = set()
    for f in files + final_files + new_inits:
        mod = module_of(f)
        if mod:
            known.add(mod)
            known.add(map_name(mod))
            known.add(unmap_name(mod))

    # 1. moves
    is_tracked = tracked(root)
    for a, b in moves:
        if args.check:
            continue
        (root / b).parent.mkdir(parents=True, exist_ok=True)
        if a in is_tracked:
            _git(root, "mv", a, b)
        else:
            os.rename(root / a, root / b)
    if not args.check:
        for pkg in PACKAGES:
            init = root / pkg.replace(".", "/") / "__init__.py"
            if not init.exists():
                init.parent.mkdir(parents=True, exist_ok=True)
                init.write_text(f'"""{PACKAGES[pkg]}\n"""\n', encoding="utf-8")
                _git(root, "add", str(init.relative_to(root)))
        # vacated folders: only caches left
        for a, _ in moves:
            d = (root / a).parent
            while d != root and d.name != "pipelines" and d.exists():
                cache = d / "__pycache__"
                if cache.is_dir():
                    for p in cache.iterdir():
                        p.unlink()
                    cache.rmdir()
                if any(d.iterdir()):
                    break
                d.rmdir()
                d = d.parent

    # 2. references
    changed: dict[str, tuple[int, int, int]] = {}
    for f in final_files if not args.check else files:
        rel_now = f
        rel_old = old_of_new.get(f, f) if not args.check else f
        rel_new = f if not args.check else path_of(f)
        if rel_now == SELF or rel_now.startswith(SKIP_PREFIXES) or Path(rel_now).suffix not in TEXT_SUFFIXES:
            continue
        p = root / rel_now
        try:
            raw = p.read_bytes()
            if b"\0" in raw or len(raw) > 4 * 2 ** 20:
                continue
            text = raw.decode("utf-8")
        except (OSError, UnicodeDecodeError):
            continue
        if KEEP_MARK in text:
            continue
        new = text
        n_imp = n_names = n_par = 0
        if rel_now.endswith(".py"):
            old_mod, new_mod = module_of(rel_old), module_of(rel_new)
            new, n_imp = rewrite_python(new, old_mod, new_mod, rel_new.endswith("__init__.py"), known)
            new, n_par = fix_parents(new, rel_new.count("/") - rel_old.count("/"))
        new, n_names = rewrite_names(new)
        if rel_now == "pyproject.toml":
            kept = keep_contract(new)
            n_names += kept != new
            new = kept
        if new != text:
            changed[rel_new] = (n_imp, n_names, n_par)
            if not args.check:
                p.write_text(new, encoding="utf-8")

    # 3. summary
    verb = "would move" if args.check else "moved"
    print(f"relayout: {verb} {len(moves)} files; {'would rewrite' if args.check else 'rewrote'} {len(changed)} files")
    for a, b in moves:
        print(f"  mv {a} -> {b}")
    for pkg in new_inits:
        print(f"  new {pkg}")
    for f, (n_imp, n_names, n_par) in sorted(changed.items()):
        bits = [f"{n_imp} import statements"] * bool(n_imp) + [f"{n_names} names/paths"] * bool(n_names) \
            + [f"{n_par} parents[] depths"] * bool(n_par)
        print(f"  edit {f}: {', '.join(bits)}")
    layer_dirs = {layer.strip() for row in LAYERS for layer in row.split("|")}
    loose = sorted(f for f in (final_files if not args.check else [path_of(f) for f in files])
                   if f.startswith("pipelines/") and f.count("/") == 1 and f.endswith(".py")
                   and f[len("pipelines/"):-3] not in layer_dirs | {"__init__"})
    for f in loose:
        print(f"  warning: {f} is in no layer: add it to MOVES in tools/relayout.py and rerun")
    if args.check:
        return 1 if (moves or changed or new_inits) else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
