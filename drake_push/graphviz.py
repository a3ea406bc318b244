"""The rendered system diagram of each scenario (``diagrams/<name>.dot``)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

from drake_push.scenario import DIAGRAMS_DIR, Scenario

_ID = re.compile(r"(digraph _|clusters|cluster|\bs)(\d+)")


def canonical_graphviz(text: str) -> str:
    """Renumbers Drake's per-process system ids (0, 1, ... in order of appearance) so
    that the same diagram always gives the same text."""
    mapping: dict[str, str] = {}
    for match in _ID.finditer(text):
        mapping.setdefault(match.group(2), str(len(mapping)))
    lines = _ID.sub(lambda m: m.group(1) + mapping[m.group(2)], text).splitlines()
    # Drake lists the connections in hash order: sort each run of edge lines
    out, run = [], []
    for line in [*lines, ""]:
        if " -> " in line:
            run.append(line)
            continue
        out.extend(sorted(run))
        run = []
        out.append(line)
    return "\n".join(out[:-1]) + "\n"


def scenario_graphviz(scenario: Scenario) -> str:
    """Graphviz text of the diagram ``build_diagram`` makes for this scenario (the
    structure does not depend on the contact angles, so the baseline's are used)."""
    from drake_push.diagram import build_diagram
    from drake_push.planning.contact_optimizer import baseline_theta

    diagram = build_diagram(scenario, baseline_theta(scenario)).diagram
    return canonical_graphviz(diagram.GetGraphvizString(max_depth=1))


def write_scenario_graphviz(scenario: Scenario, directory: Path = DIAGRAMS_DIR) -> list[Path]:
    """Writes ``<name>.dot`` (and ``<name>.svg`` where Graphviz ``dot`` is installed)."""
    dot = Path(directory) / f"{scenario.name}.dot"
    dot.write_text(scenario_graphviz(scenario))
    written = [dot]
    if shutil.which("dot"):
        svg = dot.with_suffix(".svg")
        subprocess.run(["dot", "-Tsvg", str(dot), "-o", str(svg)], check=True)
        written.append(svg)
    return written
