"""End to end in a real browser: headless Chromium (Debian's package) driven by playwright.

Loads the viewer's page, checks that the WebGL canvas is drawn (a screenshot that is not blank),
moves wire 1's slider with the keyboard as a person would, and reads the tip readout change on
the page. ``make test`` installs Chromium when it is missing; the test skips (saying why) only
where no browser can be started.
"""

from __future__ import annotations

import io
import re
import time

import numpy as np
import pytest

pytestmark = pytest.mark.slow

playwright = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install -e '.[dev]')")


def _browser_or_skip():
    from activecath.viewer.browser import BrowserUnavailable, chromium_path

    try:
        return chromium_path()
    except BrowserUnavailable as exc:
        pytest.skip(str(exc))


def _tip_text(page) -> str:
    return page.get_by_text(re.compile(r"tip \(mm\):")).first.inner_text()


def _wait_for(predicate, timeout: float = 30.0, what: str = "condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")


def test_page_draws_and_a_slider_moves_the_tip(tmp_path):
    from activecath.design.units import MM
    from activecath.viewer import CatheterViewer
    from activecath.viewer.browser import headless_page, wait_for_client

    _browser_or_skip()
    with CatheterViewer("liu2020", "cosserat", port=0, models=["cosserat"]) as viewer, \
            headless_page(viewer.url, width=1200, height=800) as page:
        wait_for_client(viewer.server)
        text0 = _wait_for(lambda: _tip_text(page), what="the tip readout")
        assert "25.000" in text0  # straight: the tip at z = 25 mm

        # The WebGL canvas is drawn: its screenshot has the catheter's colours on the background.
        canvas = page.locator("canvas").first
        shot = _wait_for(lambda: _drawn(canvas.screenshot()), what="a drawn canvas")
        shot.save(tmp_path / "canvas.png")

        # Move wire 1's slider through the page: focus its thumb and press the right arrow.
        thumb = page.locator("[role=slider]").first
        thumb.focus()
        for _ in range(30):  # 30 steps of 0.1 N
            page.keyboard.press("ArrowRight")
        text1 = _wait_for(lambda: (t := _tip_text(page)) != text0 and "25.000" not in t and t,
                          what="the tip readout to change")
        _wait_for(lambda: abs(viewer.wire_sliders[0].value - 3.0) < 1e-9, what="the slider at 3 N")
        _wait_for(lambda: viewer.shape.wire_tensions[0] == pytest.approx(3.0), what="the 3 N shape")
        tip_on_page = [float(v) for v in re.search(r"tip \(mm\):\s*([^\n]+)", _tip_text(page)).group(1).split(",")]
        np.testing.assert_allclose(tip_on_page, viewer.shape.tip_position / MM, atol=1e-3)
        assert tip_on_page[0] > 1.0 and text1  # bent toward wire 1 (+x) by millimetres

        # The redrawn canvas differs from the straight one.
        after = _wait_for(lambda: _differs(_drawn(canvas.screenshot()), shot), what="the canvas to change")
        after.save(tmp_path / "canvas_after.png")


def _drawn(png: bytes):
    """The screenshot as an image if it shows more than a blank background, else None."""
    from PIL import Image

    image = Image.open(io.BytesIO(png)).convert("RGB")
    pixels = np.asarray(image).reshape(-1, 3).astype(int)
    background = np.median(pixels, axis=0)
    drawn = np.abs(pixels - background).sum(axis=1) > 60
    colours = len(np.unique(pixels[drawn], axis=0)) if drawn.any() else 0
    # The catheter and the grid cover a few per cent of the view in dozens of shades.
    return image if drawn.mean() > 0.005 and colours > 20 else None


def _differs(image, reference):
    if image is None:
        return None
    a = np.asarray(image).astype(int)
    b = np.asarray(reference).astype(int)
    return image if a.shape == b.shape and (np.abs(a - b).sum(axis=2) > 60).mean() > 0.001 else None
