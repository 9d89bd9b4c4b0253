"""`cosim verify`'s report.html as a customer sees it: opened in a real browser (headless
Chromium over the DevTools protocol, tests/browser.py), it renders its title and sections, every
figure loads, nothing goes to the console as an error or fails to load, and its screenshot is not
blank; both for a report with a violation figure and for one where everything passes. The checks
themselves are shown to fail on a page with a script error and a missing image."""

from __future__ import annotations

import io
import shutil
from pathlib import Path

import pytest
from browser import Browser, Page, chromium
from PIL import Image

from cosim.cli import main

pytestmark = pytest.mark.skipif(chromium() is None, reason="chromium is not installed (apt-get install chromium; "
                                                           ".ci/run installs it)")

# What a reader would not notice is wrong in the Markdown but would in a browser: the encoding and
# the escaping of the plan's own text.
DESCRIPTION = "Tiefe ± 0,5 m — <b>not bold</b> & café"

PLAN = f"""
description = "{DESCRIPTION}"
system = "loop.ssp"
stop_time = 5.0
step = 0.01
{{cases}}
[[requirement]]
id = "DEPTH"
text = "stays above {{max}} m"
kind = "bound"
signal = "plant.z"
max = {{max}}

[[requirement]]
id = "NO-ERROR"
kind = "error"
"""

# The controller reads 1 m more from 1 s on: the vehicle dives past 0.5 m at ~1.2 s, as the case expects.
BIASED = """
[[case]]
name = "biased sensor"
[[case.fault]]
variable = "controller.z"
kind = "bias"
value = 1.0
start = 1.0
[case.expect]
DEPTH = "violated"
"""

# The parts of a page a reader sees: its title, the headings, the size every image decoded to.
LOOK = """({
  title: document.title,
  headings: Array.from(document.querySelectorAll('h1, h2')).map(h => h.tagName + ' ' + h.textContent),
  text: document.body.innerText,
  bold: document.querySelectorAll('b').length,
  images: Array.from(document.images).map(i => ({complete: i.complete, width: i.naturalWidth,
                                                 height: i.naturalHeight, shown: i.getBoundingClientRect().width,
                                                 src: i.src.slice(0, 40)})),
})"""


def verify(folder: Path, loop_ssp: Path, cases: str, bound: float) -> Path:
    """cosim verify on a 5 s run of the depth loop: the folder it wrote."""
    folder.mkdir()
    shutil.copy(loop_ssp, folder / "loop.ssp")
    plan = folder / "plan.toml"
    plan.write_text(PLAN.format(cases=cases, max=bound))
    out = folder / "verify"
    assert main(["verify", str(plan), "--out", str(out), "--workers", "1"]) == 0
    return out


@pytest.fixture(scope="module")
def violated(fmus, loop_ssp, tmp_path_factory) -> Path:
    return verify(tmp_path_factory.mktemp("report") / "violated", loop_ssp, BIASED, 0.5)


@pytest.fixture(scope="module")
def passed(fmus, loop_ssp, tmp_path_factory) -> Path:
    return verify(tmp_path_factory.mktemp("report") / "passed", loop_ssp, "", 50.0)


@pytest.fixture(scope="module")
def browser():
    with Browser() as b:
        yield b


def problems(page: Page, look: dict) -> list[str]:
    """All that went wrong: what the browser reported, and every image that did not decode."""
    return page.problems + [f"image {i['src']}... not loaded ({i['width']} x {i['height']})"
                            for i in look["images"] if not (i["complete"] and i["width"] > 0 and i["height"] > 0)]


def painted(png: bytes) -> tuple[float, float]:
    """The screenshot's share of pixels other than its background (its commonest colour), and of
    coloured ones (not white, grey or black: what only a figure paints)."""
    image = Image.open(io.BytesIO(png)).convert("RGB")
    counts = image.getcolors(maxcolors=image.width * image.height)
    assert counts is not None
    total = image.width * image.height
    background = max(counts)[0]
    coloured = sum(n for n, (r, g, b) in counts if max(r, g, b) - min(r, g, b) > 20)
    return 1 - background / total, coloured / total


def test_the_checks_fail_on_a_script_error_a_console_error_and_images_that_do_not_load(browser, tmp_path):
    page_file = tmp_path / "bad.html"
    page_file.write_text("<!DOCTYPE html><html><head><title>Bad</title></head><body><h1>Bad</h1>"
                         '<img src="missing.png"><img src="data:image/png;base64,AAAA">'
                         '<script>console.error("deliberate"); undefinedFunction();</script></body></html>')
    page = browser.open(page_file)
    look = page.evaluate(LOOK)
    found = "\n".join(problems(page, look))
    assert "console.error: deliberate" in found
    assert "ReferenceError: undefinedFunction is not defined" in found
    assert "net::ERR_FILE_NOT_FOUND" in found and "missing.png" in found
    assert found.count("not loaded (0 x 0)") == 2  # the missing file and the PNG that does not decode


def test_a_report_with_a_violation_renders_its_figure_without_an_error(browser, violated):
    page = browser.open(violated / "report.html")
    look = page.evaluate(LOOK)
    assert problems(page, look) == []
    assert look["title"] == "Verification: plan.toml"
    assert look["headings"][0] == "H1 Verification: plan.toml"
    assert {"H2 Requirements", "H2 Verdicts", "H2 Tightest margins", "H2 Faults", "H2 Violations"} <= set(
        look["headings"])
    # the plan's text is shown as written: decoded as UTF-8, its markup escaped
    assert DESCRIPTION in look["text"] and look["bold"] == 0
    assert "violated, as expected" in look["text"] and "ALL AS EXPECTED" in look["text"]
    # one image per figure written, each decoded at the PNG's own size and laid out in the page
    figures = sorted((violated / "figures").glob("*.png"))
    assert len(figures) == 1 and len(look["images"]) == 1
    with Image.open(figures[0]) as png:
        size = png.size
    image = look["images"][0]
    assert (image["width"], image["height"]) == size and image["src"].startswith("data:image/png;base64,")
    assert 0 < image["shown"] <= browser.width
    ink, coloured = painted(page.screenshot())
    assert ink > 0.05 and coloured > 0.05  # text and tables, and the figure's curves and fault shading


def test_a_report_where_everything_passes_renders_without_an_error(browser, passed):
    assert not (passed / "figures").exists() or not any((passed / "figures").iterdir())
    page = browser.open(passed / "report.html")
    look = page.evaluate(LOOK)
    assert problems(page, look) == []
    assert look["title"] == "Verification: plan.toml" and look["images"] == []
    assert {"H1 Verification: plan.toml", "H2 Requirements", "H2 Verdicts", "H2 Tightest margins"} <= set(
        look["headings"])
    assert "H2 Violations" not in look["headings"]
    assert "ALL AS EXPECTED" in look["text"] and "pass" in look["text"]
    ink, _ = painted(page.screenshot())
    assert ink > 0.02
