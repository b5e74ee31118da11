"""tools/relayout.py: references to the old module names are rewritten by name, idempotently, and the
tree it produced has nothing left to do (the lead reruns it on main after merging other branches).

relayout: leave this file as it is (it names the old modules on purpose)
"""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("relayout", REPO / "tools" / "relayout.py")
relayout = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(relayout)

KNOWN = {name for old in ("pipelines", "pipelines.evaluate", "pipelines.config", "pipelines.sensitivity",
                          "pipelines.sensitivity.plots", "pipelines.sensitivity.run", "pipelines.lake",
                          "pipelines.lake.store", "pipelines.nightly", "pipelines.sample")
         for name in (old, relayout.map_name(old))}

OLD = '''from pipelines import evaluate, config as cfg
from pipelines.sensitivity import (plots,
    run)  # noqa: F401
from pipelines.lake import store


def f():
    from .sample import write_samples
    from .lake.store import Lake
    from . import config


import pipelines.evaluate as ev
TARGET = "pipelines.sensitivity.plots.slope_suffix"
DOC = "pipelines/sensitivity/plots.py, pipelines/sensitivity/ and pipelines/lake/store.py"
'''

NEW = '''from pipelines.jobs import evaluate
from pipelines.settings import config as cfg
from pipelines.views import sensitivity_plots as plots
from pipelines.jobs.sensitivity import run  # noqa: F401
from pipelines.lake import store


def f():
    from ..jobs.sample import write_samples
    from ..lake.store import Lake
    from ..settings import config


import pipelines.jobs.evaluate as ev
TARGET = "pipelines.views.sensitivity_plots.slope_suffix"
DOC = "pipelines/views/sensitivity_plots.py, pipelines/jobs/sensitivity/ and pipelines/lake/store.py"
'''


def _rewrite(text: str, old_module: str, new_module: str) -> str:
    text, _ = relayout.rewrite_python(text, old_module, new_module, False, KNOWN)
    return relayout.rewrite_names(text)[0]


def test_every_form_of_reference_is_rewritten_from_the_files_new_place():
    assert _rewrite(OLD, "pipelines.nightly", "pipelines.flows.nightly") == NEW


def test_a_second_run_changes_nothing():
    assert _rewrite(NEW, "pipelines.flows.nightly", "pipelines.flows.nightly") == NEW


def test_a_relative_import_written_before_the_move_is_resolved_from_the_old_place():
    # another branch's new line in nightly.py, merged after the file moved to flows/
    stale = "from .sample import write_samples\nfrom ..lake import Lake\n"
    assert _rewrite(stale, "pipelines.flows.nightly", "pipelines.flows.nightly") == \
        "from ..jobs.sample import write_samples\nfrom ..lake import Lake\n"


def test_the_mapping_never_moves_a_new_name_again():
    for new in relayout.MOVES.values():
        assert relayout.map_name(new) == new
    assert relayout.path_of("pipelines/sensitivity/plots.py") == "pipelines/views/sensitivity_plots.py"
    assert relayout.path_of("pipelines/optimize/runner.py") == "pipelines/jobs/optimize/runner.py"
    assert relayout.path_of("pipelines/cli.py") == "pipelines/cli.py"


def test_parents_depth_follows_the_move():
    text = 'QUERIES_DIR = Path(__file__).resolve().parents[1] / "queries"\n'
    assert relayout.fix_parents(text, 1)[0] == 'QUERIES_DIR = Path(__file__).resolve().parents[2] / "queries"\n'


def test_this_tree_is_laid_out():
    out = subprocess.run([sys.executable, str(REPO / "tools" / "relayout.py"), "--check", "--root", str(REPO)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "would move 0 files; would rewrite 0 files" in out.stdout
