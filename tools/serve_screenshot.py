"""Take docs/serve.png, the README's picture of `pipeline serve`: Debian's chromium through Playwright.

    .venv/bin/python tools/serve_screenshot.py [OUT.png]
"""

import shutil
import sys
from pathlib import Path

import pipeline as pl
from pipeline.serve.server import Served

SIZE = (320, 240)
ZOOM = 1


def main(out: Path) -> None:
    from playwright.sync_api import sync_playwright

    frame = pl.render(pl.scene_path("default.toml"), size=SIZE, trace=True)
    served = Served(frame).start()
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=shutil.which("chromium"), headless=True)
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(served.url)
            page.wait_for_selector("body[data-ready=yes]")
            page.select_option("#zoom", str(ZOOM))
            page.select_option("#objects", "2")                    # the ball
            page.click("#stages button[data-stage='rasterise']")
            x, y = 215, 95                                         # a pixel on the ball, window coordinates
            page.click("#fb", position={"x": x + 0.5, "y": SIZE[1] - 1 - y + 0.5})
            page.wait_for_selector("#pixel-final")
            page.fill("#vertex-id", "700")
            page.click("#show-vertex")
            page.click("#shader-pixel")
            for _ in range(4):
                page.click("#shader-moves button[data-move='step']")
            page.fill("#watch-input", "n.z")
            page.click("#watch-form button")
            page.wait_for_selector("#shader-watches tr")
            page.screenshot(path=str(out), full_page=False)
            browser.close()
    finally:
        served.stop()
    print(out)


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "docs" / "serve.png"))
