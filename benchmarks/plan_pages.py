#!/usr/bin/env python3
"""A race plan's HTML page on a real course: its size, the time to write it, and the time the
browser takes to draw it (the issue asks under 10 MB and drawn within 2 s).

    python benchmarks/plan_pages.py [--shared ../shared/data] [--course tokyo2020-men-itt.gpx]
                                    [--rider ganna] [--repeats 3]

Builds the course, fits the rider and plans him in calm air (the CLI, as the pipeline does), then
times ``ttpace step plan-page`` (a fresh process, so Python's start is in it) and loads the page
in Debian's headless chromium (selenium, /usr/bin/chromedriver) on a desktop window and a phone's:
"drawn" is the page's clock (performance.now(), from the navigation's start) when every plotly
div holds its SVG, best of ``--repeats``, and the renderer's main-thread CPU time, which a
machine shared with other jobs does not inflate as it does the wall time. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
WINDOWS = {"desktop 1280 x 900": (1280, 900), "phone 390 x 844": (390, 844)}
DRAWN_JS = """
const done = arguments[arguments.length - 1];
function check() {
  const divs = Array.from(document.querySelectorAll('.plotly-graph-div'));
  if (divs.length && divs.every(d => d.querySelectorAll('svg.main-svg path').length > 10)) {
    done(performance.now());
  } else { requestAnimationFrame(check); }
}
check();
"""


def ttpace(*args) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ttpace.cli.main", *map(str, args)], check=True, cwd=REPO,
                   stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def drawn(page: Path, size, repeats: int) -> dict:
    """The page's draw in a fresh chromium: wall time to every plot's SVG [ms] (best of
    ``repeats``), and the renderer's main-thread CPU time of the first load (plotly.js compiled
    cold) and of the best later one [s] (Chrome's Performance metrics in thread ticks, which a
    loaded machine's waiting leaves out)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"):
        options.add_argument(arg)
    drv = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
    drv.execute_cdp_cmd("Performance.enable", {"timeDomain": "threadTicks"})

    def cpu_s():
        metrics = drv.execute_cdp_cmd("Performance.getMetrics", {})["metrics"]
        return next(m["value"] for m in metrics if m["name"] == "TaskDuration")

    try:
        drv.set_window_size(*size)
        drv.set_script_timeout(120)
        walls, cpus = [], []
        for _ in range(repeats):
            drv.get("about:blank")
            before = cpu_s()
            drv.get(page.as_uri())
            walls.append(drv.execute_async_script(DRAWN_JS))
            cpus.append(cpu_s() - before)
        return {"wall_ms": min(walls), "cold_cpu_s": cpus[0], "warm_cpu_s": min(cpus[1:] or cpus)}
    finally:
        drv.quit()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", default=str(REPO.parent / "shared/data"))
    ap.add_argument("--course", default="tokyo2020-men-itt.gpx")
    ap.add_argument("--rider", default="ganna")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        course, rider, plan, page = tmp / "course.parquet", tmp / "rider.json", tmp / "calm.csv", tmp / "page.html"
        ttpace("course", Path(a.shared) / "courses" / a.course, "-o", course)
        card = REPO / "data/riders" / f"{a.rider}.yaml"
        ttpace("fit", REPO / "data/riders" / f"{a.rider}.mmp.csv", "--card", card, "-o", rider)
        ttpace("optimize", "--course", course, "--rider", rider, "--rider-card", card, "-o", plan)
        write_s = min(ttpace("step", "plan-page", "--course", course, "--plan", plan, "-o", page)
                      for _ in range(a.repeats))
        size_mb = page.stat().st_size / 1e6
        print("| what | case | result | note |\n| --- | --- | --- | --- |")
        print(f"| plan page, size | {a.course}, {a.rider}, calm | {size_mb:.2f} MB | target < 10 MB |")
        print(f"| plan page, written | same, `ttpace step plan-page` (a fresh process) | {write_s:.2f} s | |")
        for name, size in WINDOWS.items():
            d = drawn(page, size, a.repeats)
            print(f"| plan page, drawn in chromium | same, {name} | {d['wall_ms']:.0f} ms wall; main-thread CPU "
                  f"{d['cold_cpu_s']:.2f} s first load, {d['warm_cpu_s']:.2f} s later | target < 2 s; wall from the "
                  "navigation's start to every plot's SVG |")

if __name__ == "__main__":
    main()
