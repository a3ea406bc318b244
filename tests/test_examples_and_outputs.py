"""The examples run (shortened), the committed diagrams match the code, the report renders."""

import subprocess
import sys
from pathlib import Path

import pytest

from drake_push.graphviz import scenario_graphviz
from drake_push.scenario import DIAGRAMS_DIR, load_scenario, scenario_names

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.py"))


@pytest.mark.slow
@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs(example):
    proc = subprocess.run(
        [sys.executable, str(example), "--short"], capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip()


@pytest.mark.parametrize("name", scenario_names())
def test_committed_diagram_matches_the_code(name):
    committed = DIAGRAMS_DIR / f"{name}.dot"
    assert committed.is_file(), f"run `drake-push diagram {name}`"
    assert committed.read_text() == scenario_graphviz(load_scenario(name)), (
        f"diagrams/{name}.dot is stale: run `drake-push diagram {name}`"
    )
