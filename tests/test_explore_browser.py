"""The explorer page in a real browser: Playwright (Python) driving Debian's Chromium.

One server (``quaderr explore --port 0 --no-browser --calibration CAL``) runs for the module
in a subprocess on 127.0.0.1 and is always stopped; its stderr must hold no traceback.  Without
/usr/bin/chromium (or Playwright) the tests skip, except under ``CI=true``, where that fails.
Screenshots of every state go to ``tests/artifacts/explore/`` (git-ignored).
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np
import pytest

from quaderr import Calibration, Distortion, error_metrics, exact_error
from quaderr.cli import main
from quaderr.explore.state import UNITS, parse_query

CHROMIUM = Path("/usr/bin/chromium")
ARTIFACTS = Path(__file__).parent / "artifacts" / "explore"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--disable-sync",
]
METRICS = (("peak", "metric-peak"), ("peak_to_peak", "metric-peak-to-peak"),
           ("rms", "metric-rms"), ("dc", "metric-dc"))
#: The calibration the server loads (a 3rd harmonic needs the harmonic model).
CAL_DISTORTION = Distortion(cos_offset=0.012, sin_offset=-0.004, cos_amplitude=0.41,
                            sin_amplitude=0.43, sin_phase=math.radians(1.5),
                            cos_harmonics={3: (0.006, 0.4)})


def _unavailable(reason: str) -> None:
    if os.environ.get("CI") == "true":
        pytest.fail(f"browser tests must run in CI: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def sync_api() -> object:
    if not CHROMIUM.exists():
        _unavailable(f"{CHROMIUM} is missing (apt-get install chromium)")
    try:
        from playwright import sync_api
    except ImportError:
        _unavailable("the playwright package is missing (pip install -e '.[test]')")
    return sync_api


class _Server:
    def __init__(self, proc: subprocess.Popen[str], url: str) -> None:
        self.proc = proc
        self.url = url
        self.stderr: list[str] = []
        self._reader = threading.Thread(target=self._drain, daemon=True)
        self._reader.start()

    def _drain(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.stderr.append(line)

    def stop(self) -> str:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:  # pragma: no cover - a hung server
            self.proc.kill()
            self.proc.wait(timeout=10)
        self._reader.join(timeout=5)
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream is not None:
                stream.close()
        return "".join(self.stderr)


@pytest.fixture(scope="module")
def calibration_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("explore") / "cal.json"
    path.write_text(Calibration.from_distortion(CAL_DISTORTION).to_json(), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def server_process(sync_api: object,
                   calibration_file: Path) -> Iterator[subprocess.Popen[str]]:
    """The server starting (it boots while the browser launches)."""
    code = "import sys; from quaderr.cli import main; sys.exit(main())"
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "explore", "--port", "0", "--no-browser",
         "--address", "127.0.0.1", "--calibration", str(calibration_file)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        yield proc
    finally:
        if proc.poll() is None:  # the server fixture did not take it over
            proc.kill()
            proc.communicate(timeout=10)


@pytest.fixture(scope="module")
def server(server_process: subprocess.Popen[str], context: object) -> Iterator[_Server]:
    proc = server_process
    assert proc.stdout is not None
    line = proc.stdout.readline()
    match = re.search(r"http://localhost:(\d+)/", line)
    if match is None:
        proc.kill()
        _, err = proc.communicate(timeout=10)
        pytest.fail(f"the server printed no address: {line!r}, stderr: {err[-2000:]}")
    port = int(match.group(1))
    assert port > 0
    srv = _Server(proc, f"http://127.0.0.1:{port}/")
    try:
        yield srv
    finally:
        log = srv.stop()
        assert "Traceback" not in log, log[-4000:]


@pytest.fixture(scope="module")
def context(sync_api: object, server_process: subprocess.Popen[str],
            tmp_path_factory: pytest.TempPathFactory) -> Iterator[object]:
    user_data = tmp_path_factory.mktemp("chromium-profile")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    with sync_api.sync_playwright() as p:  # type: ignore[attr-defined]
        ctx = p.chromium.launch_persistent_context(
            str(user_data), executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS,
            viewport={"width": 1280, "height": 800},
        )
        try:
            yield ctx
        finally:
            ctx.close()


@pytest.fixture
def page(context: object, server: _Server) -> Iterator[object]:
    pg = context.new_page()  # type: ignore[attr-defined]
    pg.set_default_timeout(15_000)
    try:
        yield pg
    finally:
        pg.close()


# ------------------------------------------------------------------ helpers
def _open(page: object, server: _Server, query: str = "") -> None:
    page.goto(server.url + query)  # type: ignore[attr-defined]
    page.get_by_test_id("metric-peak").wait_for()  # type: ignore[attr-defined]


def _shot(page: object, name: str) -> None:
    path = ARTIFACTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)  # type: ignore[attr-defined]
    print(f"screenshot: {path}")


def _shown(page: object) -> dict[str, str]:
    return {name: page.get_by_test_id(tid).inner_text().strip()  # type: ignore[attr-defined]
            for name, tid in METRICS}


def _expected(d: Distortion) -> dict[str, str]:
    m = error_metrics(d)
    return {name: f"{math.degrees(float(getattr(m, name))):.9g}" for name, _ in METRICS}


def _state_of(page: object) -> object:
    return parse_query(urlsplit(page.url).query)  # type: ignore[attr-defined]


def _wait_for_change(page: object, old: str, testid: str = "metric-rms") -> None:
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        if page.get_by_test_id(testid).inner_text().strip() != old:  # type: ignore[attr-defined]
            return
        page.wait_for_timeout(50)  # type: ignore[attr-defined]  (pumps Playwright's events)
    raise AssertionError(f"{testid} stayed at {old!r}")


def _wait_for_url(page: object, fragment: str, present: bool = True) -> None:
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        if (fragment in page.url) == present:  # type: ignore[attr-defined]
            return
        page.wait_for_timeout(50)  # type: ignore[attr-defined]  (pumps Playwright's events)
    raise AssertionError(f"URL {page.url!r}: {fragment!r} present={not present}")  # type: ignore[attr-defined]


def _source(page: object, name: str, column: str) -> np.ndarray:
    values = page.evaluate(  # type: ignore[attr-defined]
        "([name, column]) => Array.from(Bokeh.documents[0].get_model_by_name(name).data[column])",
        [name, column],
    )
    return np.asarray(values, dtype=np.float64)


def _drag(page: object, control: str, dx: float) -> None:
    """Drag the slider handle of ``control`` by ``dx`` pixels, in small steps."""
    handle = page.locator(f"{control} .noUi-handle")  # type: ignore[attr-defined]
    box_input = page.locator(f"{control} input")  # type: ignore[attr-defined]
    before = box_input.input_value()
    for _attempt in range(3):
        handle.scroll_into_view_if_needed()
        page.wait_for_timeout(300)  # type: ignore[attr-defined]
        box = handle.bounding_box()
        x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.mouse.move(x, y)  # type: ignore[attr-defined]
        page.mouse.down()  # type: ignore[attr-defined]
        for step in range(1, 9):
            page.mouse.move(x + dx * step / 8, y)  # type: ignore[attr-defined]
            page.wait_for_timeout(30)  # type: ignore[attr-defined]
        page.mouse.up()  # type: ignore[attr-defined]
        page.wait_for_timeout(200)  # type: ignore[attr-defined]
        if box_input.input_value() != before:
            return
    raise AssertionError(f"dragging {control} did not move it")


def _settled(page: object, state: object | None = None) -> object:
    """Wait until the views show ``state`` (default: the state in the URL); return it."""
    deadline = time.monotonic() + 30  # polls; a loaded machine can lag a drag by >10 s
    while True:
        current = _state_of(page) if state is None else state
        expected = _expected(current.distortion())  # type: ignore[attr-defined]
        if _shown(page) == expected or time.monotonic() > deadline:
            break
        page.wait_for_timeout(50)  # type: ignore[attr-defined]
    assert _shown(page) == expected
    return current


# ------------------------------------------------------------------ tests
QUERY = ("?cos_offset=0.1&sin_amplitude=1.05&sin_phase_deg=2&common_cos=0.01"
         "&cos_harmonic_3_amplitude=0.004&cos_harmonic_3_phase_deg=20"
         "&sin_harmonic_2_amplitude=0.003&unit=arcmin")


def test_query_restores_the_state_and_the_metrics_are_exact(
    page: object, server: _Server, capsys: pytest.CaptureFixture[str]
) -> None:
    _open(page, server, QUERY)
    state = parse_query(QUERY)
    d = state.distortion()
    assert _shown(page) == _expected(d)
    assert page.get_by_test_id("winding-class").inner_text().startswith(  # type: ignore[attr-defined]
        "class m = 0: origin inside")
    # the error view is the exact error, in the unit of the query
    theta = 2 * np.pi * np.arange(2048) / 2048
    np.testing.assert_allclose(_source(page, "qx-error", "exact"),
                               exact_error(theta, d) * UNITS["arcmin"], rtol=0, atol=1e-9)
    assert page.locator(".qx-cos_offset input").input_value() == "0.100000"  # type: ignore[attr-defined]
    # the "copy" control: the command line reproduces the metrics with `quaderr error`
    command = page.locator(".qx-command textarea").input_value()  # type: ignore[attr-defined]
    assert command == state.command_line()
    # the copy buttons put the command, the JSON and the link on the clipboard
    page.context.grant_permissions(["clipboard-read", "clipboard-write"])  # type: ignore[attr-defined]
    for button, expected in ((".qx-copy-command", command),
                             (".qx-copy-json", state.distortion_json()),
                             (".qx-copy-link", page.url)):  # type: ignore[attr-defined]
        page.locator(f"{button} button").click()  # type: ignore[attr-defined]
        assert page.evaluate("navigator.clipboard.readText()") == expected  # type: ignore[attr-defined]
    assert json.loads(page.locator(".qx-json textarea").input_value()) == d.describe()  # type: ignore[attr-defined]
    _shot(page, "1-query-1280x800")
    capsys.readouterr()
    assert main([*command.split()[1:], "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["unit"] == "arcmin"
    shown = _shown(page)
    for name in ("peak", "peak_to_peak", "rms", "dc"):
        assert f"{result[name] / 60:.9g}" == shown[name]


def test_origin_outside_names_the_class_and_the_paper_equation(page: object,
                                                                server: _Server) -> None:
    _open(page, server, "?cos_offset=1.5")
    assert _shown(page) == _expected(Distortion(cos_offset=1.5))
    text = page.get_by_test_id("winding-class").inner_text()  # type: ignore[attr-defined]
    assert "origin outside the curve: the error jumps by 360 deg" in text
    eq = page.get_by_test_id("paper-equation")  # type: ignore[attr-defined]
    assert eq.get_attribute("data-eq") == "21c"
    printed = _source(page, "qx-error", "printed")
    assert np.isfinite(printed).all()
    _shot(page, "2-origin-outside")


def test_slider_and_number_box_update_the_views(page: object, server: _Server) -> None:
    _open(page, server, "?cos_offset=0.1")
    before = _shown(page)
    spectrum_before = page.get_by_test_id("spectrum-table").inner_text()  # type: ignore[attr-defined]
    _drag(page, ".qx-sin_amplitude", 48)
    _wait_for_url(page, "sin_amplitude=")
    state = _settled(page)
    assert state.values["sin_amplitude"] > 1.0  # type: ignore[attr-defined]
    assert _shown(page) != before
    assert page.get_by_test_id("spectrum-table").inner_text() != spectrum_before  # type: ignore[attr-defined]
    _shot(page, "3-slider-moved")

    box_input = page.locator(".qx-cos_phase_deg input")  # type: ignore[attr-defined]
    box_input.fill("3.5")
    box_input.press("Enter")
    _wait_for_url(page, "cos_phase_deg=3.5")
    state = _settled(page)
    assert state.values["cos_phase_deg"] == 3.5  # type: ignore[attr-defined]
    curve = _source(page, "qx-curve", "x")[:2048]
    _sin, cos = state.distortion().signals(2 * np.pi * np.arange(2048) / 2048)  # type: ignore[attr-defined]
    np.testing.assert_allclose(curve, cos, rtol=0, atol=1e-12)
    _shot(page, "4-value-typed")


def test_add_and_remove_a_harmonic(page: object, server: _Server) -> None:
    _open(page, server, "?cos_offset=0.05")
    base = _shown(page)
    page.locator(".qx-add-harmonic button").click()  # type: ignore[attr-defined]
    _wait_for_url(page, "cos_harmonic_2_amplitude=0.01")
    _settled(page)
    assert _shown(page) != base
    page.locator(".qx-add-harmonic button").click()  # type: ignore[attr-defined]
    _wait_for_url(page, "cos_harmonic_3_amplitude=0.01")
    _settled(page)
    _shot(page, "5-harmonics-added")
    page.locator(".qx-remove button").first.click()  # type: ignore[attr-defined]
    _wait_for_url(page, "cos_harmonic_2_amplitude", present=False)
    assert "cos_harmonic_3_amplitude=0.01" in page.url  # type: ignore[attr-defined]
    page.locator(".qx-remove button").first.click()  # type: ignore[attr-defined]
    _wait_for_url(page, "cos_harmonic_3_amplitude", present=False)
    _settled(page)
    assert _shown(page) == base
    _shot(page, "6-harmonics-removed")


def test_the_loaded_calibration_is_the_first_state_and_a_preset(page: object,
                                                              server: _Server) -> None:
    _open(page, server)
    shown = {k: float(v) for k, v in _shown(page).items()}
    m = error_metrics(CAL_DISTORTION)
    for name, _ in METRICS:
        # the page scales the distortion to a mean amplitude 1: the error is unchanged
        assert shown[name] == pytest.approx(math.degrees(float(getattr(m, name))), rel=1e-8,
                                            abs=1e-12)
    _shot(page, "7-calibration-loaded")
    select = page.locator(".qx-preset select")  # type: ignore[attr-defined]
    select.select_option(label="ideal sensor (no distortion)")
    _settled(page, parse_query(""))
    label = next(o for o in select.locator("option").all_inner_texts() if "cal.json" in o)
    select.select_option(label=label)
    _wait_for_url(page, "cos_harmonic_3_amplitude=")
    for name, value in _shown(page).items():
        assert float(value) == pytest.approx(shown[name], rel=1e-12, abs=1e-12)


def test_bad_input_is_refused_with_a_message(page: object, server: _Server) -> None:
    _open(page, server, "?cos_offset=nan&sin_harmonic_1_amplitude=0.1&sin_offset=0.2")
    message = page.get_by_test_id("input-error")  # type: ignore[attr-defined]
    message.wait_for()
    text = message.inner_text()
    assert "cos_offset must be finite" in text
    assert "must be an integer >= 2" in text
    assert _shown(page) == _expected(Distortion(sin_offset=0.2))  # the rest is applied
    _shot(page, "8-bad-query")

    page.locator(".qx-add-harmonic button").click()  # type: ignore[attr-defined]
    _wait_for_url(page, "cos_harmonic_2_amplitude=0.01")
    page.get_by_test_id("input-error").wait_for(state="hidden")  # an accepted change clears it
    _settled(page)
    good = _shown(page)
    order = page.locator(".qx-order input").first  # type: ignore[attr-defined]
    order.fill("1")
    order.press("Enter")
    page.get_by_test_id("input-error").wait_for()  # type: ignore[attr-defined]
    assert "order must be an integer >= 2, got 1" in page.get_by_test_id(  # type: ignore[attr-defined]
        "input-error").inner_text()
    assert _shown(page) == good  # the views keep the last accepted state
    _shot(page, "9-order-below-2")

    page.locator(".qx-add-harmonic button").click()  # type: ignore[attr-defined]
    second = page.locator(".qx-order input").nth(1)  # type: ignore[attr-defined]
    second.fill("3")
    second.press("Enter")
    order.fill("3")
    order.press("Enter")
    deadline = time.monotonic() + 10
    while "given twice" not in page.get_by_test_id("input-error").inner_text():  # type: ignore[attr-defined]
        assert time.monotonic() < deadline
        page.wait_for_timeout(50)  # type: ignore[attr-defined]  (pumps Playwright's events)
    _shot(page, "10-order-repeated")
    order.fill("2")
    order.press("Enter")
    page.get_by_test_id("input-error").wait_for(state="hidden")  # type: ignore[attr-defined]
    _settled(page)

    value = page.locator(".qx-sin_offset input")  # type: ignore[attr-defined]
    value.fill("1e999")
    value.press("Enter")
    # the browser sends Infinity for a number beyond the float range: refused by name
    message.wait_for()
    deadline = time.monotonic() + 10
    while "sin_offset must be finite" not in message.inner_text():
        assert time.monotonic() < deadline
        page.wait_for_timeout(50)  # type: ignore[attr-defined]
    assert "inf" not in page.url.lower()  # type: ignore[attr-defined]
    _shot(page, "11-not-finite")


def test_usable_in_a_narrow_window(page: object, server: _Server) -> None:
    page.set_viewport_size({"width": 800, "height": 800})  # type: ignore[attr-defined]
    _open(page, server, "?sin_phase_deg=8&cos_offset=0.1")
    width = page.evaluate("document.documentElement.scrollWidth")  # type: ignore[attr-defined]
    assert width <= 800
    for selector in (".qx-controls", ".qx-error-plot", ".qx-lissajous"):
        box = page.locator(selector).first.bounding_box()  # type: ignore[attr-defined]
        assert box is not None, selector
        assert box["x"] >= 0, selector
        assert box["x"] + box["width"] <= 800, selector
    _shot(page, "12-narrow-800")
