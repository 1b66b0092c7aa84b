"""The page in a real browser: Debian's chromium driven by Playwright, one server and one page for the module.

Every number the page shows is checked against the pipeline.debug API called
here directly. Playwright's own browser download does not work on these
machines; tools/bootstrap installs chromium, as CI runs it.
"""

import shutil
import time

import numpy as np
import pytest
from serve_pixels import overlapped_pixel

from pipeline.debug import steps
from pipeline.debug.session import summary
from pipeline.debug.shader_steps import ShaderSession
from pipeline.images.files import read_image
from pipeline.serve.server import Served

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (tools/bootstrap installs it)")
CUBE = 1
ZOOM = 2          # the page's default zoom of the framebuffer picture
OPENED = {}


@pytest.fixture(scope="module")
def served(frame):
    served = Served(frame).start()
    yield served
    served.stop()


@pytest.fixture(scope="module")
def page(served):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, headless=True)
        page = browser.new_page(viewport={"width": 1280, "height": 1500})
        start = time.perf_counter()
        page.goto(served.url)
        page.wait_for_selector("body[data-ready=yes]")
        OPENED["seconds"] = time.perf_counter() - start
        yield page
        browser.close()


def click_pixel(page, frame, x, y):
    height = frame.framebuffer.height
    page.click("#fb", position={"x": (x + 0.5) * ZOOM, "y": (height - 1 - y + 0.5) * ZOOM})
    page.wait_for_selector(f"#pixel-history[data-x='{x}'][data-y='{y}']")


def test_the_page_opens_with_the_first_objects_stages(page, frame):
    assert OPENED["seconds"] < 30      # a hang guard, not a timing (benchmarks/serve_pixel.py times the page)
    stages = page.locator("#stages button").all_inner_texts()
    assert stages == steps.Stepper(frame.objects[0].trace).stages
    assert page.locator("#objects option").all_inner_texts() == [f"{i}: {o.name}" for i, o in enumerate(frame.objects)]


def test_stepping_through_the_stages_shows_each_record(page, frame):
    page.select_option("#objects", str(CUBE))
    stepper = steps.Stepper(frame.objects[CUBE].trace)
    for stage in ("fetch", "clip", "rasterise"):
        page.click(f"#stages button[data-stage='{stage}']")
        stepper.goto(stage)
        record = stepper.record[0] if isinstance(stepper.record, list) else stepper.record
        page.wait_for_function("([s, t]) => document.getElementById('record-summary').textContent === s + ': ' + t",
                               arg=[stage, summary(record)])
        assert page.locator("#record tr").count() == 1 + min(50, len(record.x if stage == "rasterise" else
                                                                      record.vertex_id if stage == "fetch" else
                                                                      record.primitive_id))
    assert page.locator("#stages button.current").inner_text() == "rasterise"


def test_a_click_on_a_pixel_shows_its_history_and_a_hover_its_values(page, frame):
    x, y = overlapped_pixel(frame)
    click_pixel(page, frame, x, y)
    expected = [str(h) for h in (steps.pixel(o.trace, x, y) for o in frame.objects) if h.fragments]
    assert page.locator("#pixel-history pre.history-text").all_inner_texts() == expected
    assert page.inner_text("#pixel-final").startswith(f"framebuffer colour ({', '.join(map(str, frame.framebuffer.color[y, x]))})")
    page.hover("#fb", position={"x": 3.5 * ZOOM, "y": (frame.framebuffer.height - 1 - 2 + 0.5) * ZOOM})
    page.wait_for_function("document.getElementById('hover').textContent.startsWith('pixel (3, 2)')")


def test_a_vertex_journey_and_its_place_in_the_spaces(page, frame):
    page.select_option("#objects", str(CUBE))
    page.fill("#vertex-id", "5")
    page.click("#show-vertex")
    page.wait_for_selector("#journey[data-vertex='5']")
    assert page.inner_text("#journey") == str(steps.vertex(frame.objects[CUBE].trace, 5))
    trace = frame.objects[CUBE].trace
    for space in ("model", "ndc", "window", "world"):
        page.select_option("#space", space)
        # a click on another vertex in the picture follows that one (the cube's corners are 3 vertices each)
        row = page.evaluate("spaces.data.vertex_id.indexOf(17)")
        x, y = page.evaluate(f"spaces.screen[{row}]")
        page.click("#spaces", position={"x": x, "y": y})
        page.wait_for_function("document.getElementById('journey').dataset.vertex !== '5'")
        picked = int(page.get_attribute("#journey", "data-vertex"))
        assert page.inner_text("#journey") == str(steps.vertex(trace, picked))
        at = page.evaluate(f"spaces.screen[spaces.data.vertex_id.indexOf({picked})]")
        assert np.hypot(at[0] - x, at[1] - y) < 1.5
        page.fill("#vertex-id", "5")
        page.click("#show-vertex")
        page.wait_for_selector("#journey[data-vertex='5']")


def test_stepping_a_fragment_shader_three_lines_with_a_watch_and_a_breakpoint(page, frame):
    x, y = overlapped_pixel(frame)
    click_pixel(page, frame, x, y)
    page.click("#shader-pixel")
    page.wait_for_selector("#shader-source li")
    last = next(o for o in reversed(frame.objects) if steps.pixel(o.trace, x, y).fragments)
    session = ShaderSession(steps.shader_trace(last.call, last.trace, pixel=(x, y)), last.call.program.fragment)
    for _ in range(3):
        page.click("#shader-moves button[data-move='step']")
        line = session.step().line
        page.wait_for_selector(f"#shader-source[data-line='{line}'] li.current[data-line='{line}']")
    page.fill("#watch-input", "n.z")
    page.click("#watch-form button")
    session.watch("n.z")
    page.wait_for_selector("#shader-watches tr")
    assert page.locator("#shader-watches td").all_inner_texts()[0] == "n.z"
    assert float(page.locator("#shader-watches td").all_inner_texts()[1]) == pytest.approx(session.values()["n.z"],
                                                                                          rel=1e-5)
    page.fill("#watch-input", "nope")                     # a mistake: the library's message at the foot
    page.click("#watch-form button")
    page.wait_for_function("document.getElementById('error').textContent.includes(\"no variable 'nope'\")")
    stop = session.trace[-1].line
    page.fill("#condition", "n.z > -2.0")
    page.click(f"#shader-source li[data-line='{stop}']")
    page.wait_for_selector(f"#shader-source li.breakpoint[data-line='{stop}']")
    page.click("#shader-moves button[data-move='continue']")
    session.break_at(stop, "n.z > -2.0")
    line = session.continue_().line
    page.wait_for_selector(f"#shader-source[data-line='{line}']")
    assert "(at a breakpoint)" in page.inner_text("#shader-where")


def test_a_frame_view_of_an_expression(page, frame):
    from pipeline.debug.frame_views import frame_view

    page.select_option("#objects", str(CUBE))
    o = frame.objects[CUBE]
    line = next(i + 1 for i, t in enumerate(o.call.program.fragment.source.text.splitlines()) if "vec3 n =" in t)
    page.fill("#view-expression", "n.z")
    page.fill("#view-line", str(line))
    page.click("#view-form button")
    page.wait_for_selector("#view-count")
    view = frame_view(o.call, o.trace, "n.z", line)
    assert page.inner_text("#view-count").startswith(f"n.z at line {line}: {view.count} fragments reached it")


def test_without_the_token_the_browser_gets_403(page, served, tmp_path):
    other = page.context.browser.new_page()
    response = other.goto(served.url.split("?")[0])
    assert response.status == 403
    other.close()
    page.screenshot(path=tmp_path / "page.png")
    shot = read_image(tmp_path / "page.png")[..., :3].astype(np.uint32)
    assert len(np.unique(shot[..., 0] << 16 | shot[..., 1] << 8 | shot[..., 2])) > 50     # a page, not a blank
