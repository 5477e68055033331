"""`repro serve`'s page in a real headless browser: load it, pick a robot, see the next pair.

Needs Debian's chromium and chromium-driver (`make browser`, which CI runs first); without
them the test is skipped.
"""

import re
import shutil
import subprocess
import sys

import pytest
from testdata import QUICK

from repro import store

CHROMIUM, DRIVER = shutil.which("chromium"), shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(
    not (CHROMIUM and DRIVER),
    reason="needs Debian's chromium and chromium-driver on PATH: run `make browser` (root)")

ROBOT_BLUE = (0x1F, 0x5F, 0xBF)  # page.js's colour of robot A


@pytest.fixture
def served(tmp_path):
    """`repro serve` of one person, in its own process: (process, page URL, run directory)."""
    serve = subprocess.Popen(
        [sys.executable, "-m", "repro", "serve", "--profile", str(QUICK), "--root",
         str(tmp_path), "--condition", "single", "--seed", "1", "--duration", "120",
         "--speed", "20", "--port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    while not any("user 0: " in line for line in lines):
        line = serve.stderr.readline()
        if not line:
            pytest.fail(f"repro serve ended early: {''.join(lines)}")
        lines.append(line)
    url = re.search(r"user 0: (\S+)", "".join(lines))[1]
    yield serve, url, next(tmp_path.glob("quick/*/single")) / "seed=0001"
    if serve.poll() is None:
        serve.terminate()
    serve.communicate(timeout=60)


@pytest.fixture
def browser():
    """Headless Chromium; selenium is imported here, not when the suite is collected."""
    webdriver = pytest.importorskip("selenium.webdriver")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1000,800"):
        options.add_argument(arg)
    driver = webdriver.Chrome(options=options,
                              service=webdriver.ChromeService(executable_path=DRIVER))
    yield driver
    driver.quit()


def blue_pixels(driver):
    """Where robot A's colour is on its canvas now: [how many pixels, the sum of their indices]."""
    return driver.execute_script("""
        const c = document.getElementById('canvas-0'), [r, g, b] = arguments[0];
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0, at = 0;
        for (let k = 0; k < d.length; k += 4)
            if (d[k] === r && d[k+1] === g && d[k+2] === b) { n += 1; at += k / 4; }
        return [n, at];""", list(ROBOT_BLUE))


@pytest.mark.slow
def test_pick_a_robot_and_see_the_next_pair_arrive(served, browser):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    serve, url, run_dir = served
    wait = WebDriverWait(browser, 60, poll_frequency=0.05)
    text = lambda css: browser.find_element(By.CSS_SELECTOR, css).text  # noqa: E731
    browser.get(url)
    wait.until(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-pair") == "1")
    a, b = browser.find_element(By.ID, "choose-0"), browser.find_element(By.ID, "choose-1")
    assert a.is_enabled() and b.is_enabled() and text("#count") == "0"
    assert "Pair 1" in text("#status")
    first = blue_pixels(browser)
    assert first[0] > 0  # robot A is drawn
    WebDriverWait(browser, 10, poll_frequency=0.05).until(
        lambda d: blue_pixels(d) != first)  # and moves (a loaded machine may draw slowly)

    picked = [int(a.get_attribute("data-winner"))]
    a.click()
    wait.until(lambda d: text("#count") == "1")
    wait.until(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-pair") == "2")
    assert "next pair is ready" in text("#status")
    picked.append(int(b.get_attribute("data-winner")))
    b.click()
    wait.until(lambda d: text("#count") == "2")

    wait.until(lambda d: "The run has ended" in text("#status"))
    assert not a.is_enabled() and not b.is_enabled()
    assert serve.wait(timeout=60) == 0
    answers = store.read_extras(run_dir)["answers"].to_pylist()
    assert [(row["pair"], row["winner_id"]) for row in answers] == [(1, picked[0]),
                                                                    (2, picked[1])]
