"""The HTML pages (a race plan's, a team plan's, the report's front page) in a real headless
browser: Debian's chromium driven by selenium through Debian's chromedriver, named by its path so
that selenium-manager downloads nothing (.ci/browser installs both). Each page loads with no
console error, sends no request beyond its own file, draws its plots, and its screenshot is not
blank, on a desktop window and a phone's.

Skipped when chromium or chromedriver is absent, except in CI (CI=true), where that is a failure:
a failed install must not pass as a skip."""

import io
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from bad_inputs import make_good

from ttpace.cli.main import main as cli

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
#: Window sizes: a laptop's and a phone's (CSS pixels of a 6" phone held upright).
WINDOWS = {"desktop": (1280, 900), "phone": (390, 844)}


def _browser_or_skip():
    missing = [str(p) for p in (CHROMIUM, CHROMEDRIVER) if not p.exists()]
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("selenium (pip install -e '.[test]')")
    if missing:
        why = f"no browser to test the pages in: {', '.join(missing)} missing (apt-get install chromium " \
              "chromium-driver, or run .ci/browser)"
        if os.environ.get("CI") == "true":
            pytest.fail(why)
        pytest.skip(why)


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    """A race plan's page, a team plan's page and a front page, made by the CLI."""
    _browser_or_skip()
    from test_plan_pages import _team_plan

    d = tmp_path_factory.mktemp("browser")
    g = make_good(d / "good", cli)
    made = {"race plan": d / "race-plan.html", "team plan": d / "team-plan.html"}
    assert cli(["step", "plan-page", "--course", str(g.course), "--plan", str(g.plan),
                "-o", str(made["race plan"])]) == 0
    folder, _, _ = _team_plan(d / "team", g.course)
    assert cli(["step", "team-page", "--course", str(g.course), "--plan", str(folder),
                "-o", str(made["team plan"])]) == 0
    report = d / "results" / "report"
    (report / "race-plans").mkdir(parents=True)
    shutil.copy(made["race plan"], report / "race-plans" / "race-plan-ganna-road.html")
    from PIL import Image, ImageDraw

    picture = Image.new("RGB", (400, 560), "white")  # the race plan's PNG, which the front page shows
    ImageDraw.Draw(picture).rectangle((40, 40, 360, 300), outline="black", fill="#4a7")
    picture.save(report / "race-plans" / "race-plan-ganna-road.png")
    assert cli(["step", "report-index", "--report-dir", str(report)]) == 0
    made["front page"] = report / "index.html"
    return made


@pytest.fixture(scope="module")
def driver():
    _browser_or_skip()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    # --no-sandbox: CI runs as root, where chromium's sandbox refuses to start.
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--hide-scrollbars"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    drv = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    drv.set_page_load_timeout(120)  # a 5 MB page on two busy cores: seconds, never minutes
    yield drv
    drv.quit()


def _requests(drv) -> list[str]:
    """The URLs the page asked for since the last call (chromium's performance log)."""
    out = []
    for entry in drv.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        if msg["method"] == "Network.requestWillBeSent":
            out.append(msg["params"]["request"]["url"])
    return out


@pytest.mark.parametrize("window", list(WINDOWS))
@pytest.mark.parametrize("kind", ["race plan", "team plan", "front page"])
def test_page_loads_offline_draws_and_is_not_blank(pages, driver, kind, window):
    from PIL import Image

    page = pages[kind]
    text = page.read_text()
    if kind != "front page":  # plotly.js names URLs in its source that it never fetches here
        start = text.index('<script id="plotlyjs">')
        text = text[:start] + text[text.index("</script>", start):]
    assert not re.search(r"https?://", text), "the page names a URL on the net"
    driver.set_window_size(*WINDOWS[window])
    driver.get_log("browser"), _requests(driver)  # what an earlier page left in the logs
    driver.get(page.as_uri())
    severe = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    assert not severe, severe
    # A plan's page: its own file, and data: or blob: URLs it makes itself, nothing else. The front
    # page shows the report's pictures beside it (file: URLs in its folder), and nothing from the net.
    own = page.parent.parent.as_uri() if kind == "front page" else page.as_uri()
    left = [u for u in _requests(driver) if not u.startswith(("data:", "blob:"))
            and not (u == own or (kind == "front page" and u.startswith(own + "/")))]
    assert not left, left
    plots = driver.execute_script(
        "return Array.from(document.querySelectorAll('.plotly-graph-div')).map("
        "d => d.querySelectorAll('svg.main-svg path').length)")
    if kind == "front page":  # the plan's picture shown (lazily: scrolled to), not a broken image
        from selenium.webdriver.support.ui import WebDriverWait

        driver.execute_script("document.images[0].scrollIntoView()")
        WebDriverWait(driver, 30).until(lambda d: d.execute_script("return document.images[0].complete"))
        assert driver.execute_script("return document.images.length + ' ' + document.images[0].naturalWidth") \
            == "1 400"
        driver.execute_script("window.scrollTo(0, 0)")
    else:
        # A map and a profile, each drawn: plotly draws every trace, axis and band as SVG paths.
        assert len(plots) == 2 and min(plots) > 10, plots
        # Hovering the profile at a point gives its km, grade, target, speed and elapsed time.
        for i in (0, 1):  # the map's course line and the profile's first panel
            label = driver.execute_script(
                f"const d = document.querySelectorAll('.plotly-graph-div')[{i}];"
                "Plotly.Fx.hover(d, [{curveNumber: 0, pointNumber: 5}], 'xy');"
                "return Array.from(d.querySelectorAll('.hoverlayer .hovertext')).map(e => e.textContent).join(' ');")
            assert all(w in label for w in ("km", "grade", "km/h", "elapsed", " W")), (i, label)
        width = driver.execute_script("return document.documentElement.scrollWidth")
        # Reads on a phone: the plots fit the window's width (the segment table scrolls on its own).
        assert width <= WINDOWS[window][0] + 1, width
    shot = np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("L"), float)
    # A blank page is one grey level; the text and plots of a page make its spread tens of levels.
    assert shot.std() > 10.0, shot.std()
