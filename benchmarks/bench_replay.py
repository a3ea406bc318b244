"""Size and write time of a full run's 3D replay (``replay.html``), and its picture.

    python benchmarks/bench_replay.py [--scenario paper_bspline_3] [--contacts optimal]
        [--fps 16 24 32] [--runs 3] [--screenshot docs/replay.png --at 30]

Simulates the whole task once, then writes the replay ``--runs`` times per frame rate
and prints the median write time and the page's size. ``--screenshot`` loads the page
in headless Chromium (Debian's ``/usr/bin/chromium``, driven by playwright), pauses the
animation at simulated time ``--at`` [s] and saves a picture of it.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from drake_push.cli import resolve_contacts
from drake_push.model.shape_factory import make_shape
from drake_push.replay import DEFAULT_FPS, write_replay
from drake_push.scenario import load_scenario
from drake_push.simulate import simulate

CHROMIUM = "/usr/bin/chromium"


def screenshot(page: Path, png: Path, at: float, *, size=(1000, 700)) -> None:
    """Saves a picture of ``page`` paused at animation time ``at`` [s]."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        tab = browser.new_page(viewport={"width": size[0], "height": size[1]})
        tab.goto(page.resolve().as_uri())
        tab.wait_for_function("typeof viewer !== 'undefined' && viewer.animator.duration > 0")
        tab.evaluate(f"viewer.animator.pause(); viewer.animator.seek({at})")
        tab.wait_for_timeout(500)  # a few rendered frames
        tab.screenshot(path=str(png))
        browser.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_bspline_3")
    parser.add_argument("--contacts", default="optimal")
    parser.add_argument("--fps", type=float, nargs="+", default=[DEFAULT_FPS])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--screenshot", type=Path, help="save a picture of the replay here")
    parser.add_argument("--at", type=float, default=30.0, help="the picture's time [s]")
    args = parser.parse_args()

    scenario = load_scenario(args.scenario)
    result = simulate(scenario, resolve_contacts(scenario, args.contacts))
    shape = make_shape(scenario.object)
    print(
        f"{scenario.name}: {result.metrics['sim_time_s']:.1f} s simulated, "
        f"{len(result.logs['time'])} log samples"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for fps in args.fps:
            times = []
            for _ in range(args.runs):
                start = time.perf_counter()
                page = write_replay(
                    result,
                    shape,
                    Path(tmp) / "replay.html",
                    robot_radius=scenario.robots.radius,
                    object_height=scenario.object.height,
                    fps=fps,
                )
                times.append(time.perf_counter() - start)
            print(
                f"fps {fps:g}: {page.stat().st_size / 1e6:.2f} MB, write "
                f"{statistics.median(times):.2f} s (median of {args.runs})"
            )
        if args.screenshot is not None:
            screenshot(page, args.screenshot, args.at)
            print(f"wrote {args.screenshot}")


if __name__ == "__main__":
    main()
