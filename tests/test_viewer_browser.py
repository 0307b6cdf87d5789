"""The viewer page in a real browser: headless Chromium (the Debian package) driven by
Playwright with the system browser; no browser is downloaded.

Without Playwright or Chromium the whole module is skipped with one line saying which is
missing (``.ci/run`` installs Chromium when it runs as root).
"""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.viewer import payload
from skyflock.viewer.page import read_document, write_page


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


try:
    from playwright.sync_api import sync_playwright
except ImportError:  # pragma: no cover - depends on the machine
    sync_playwright = None
CHROMIUM = os.environ.get("SKYFLOCK_CHROMIUM") or _chromium()
if sync_playwright is None:
    pytest.skip("browser tests: playwright is not installed (pip install -e '.[dev]')",
                allow_module_level=True)  # fmt: skip
if CHROMIUM is None:
    pytest.skip("browser tests: no Chromium on the PATH (apt-get install chromium; .ci/run "
                "installs it as root)", allow_module_level=True)  # fmt: skip

WHITE = [255, 255, 255, 255]
STATUS_FLYING = [31, 119, 180, 255]  # #1f77b4, the colour of a flying drone by status
SHORT = "run.duration=6"
SCENARIOS = {
    "2d": [SHORT],
    "3d": [SHORT, "run.dims=3"],
    "no_arena": [SHORT, 'arena.shape="none"'],
    "target": [
        SHORT,
        'mission.kind="waypoints"',
        "mission.waypoints=[[0.0, 0.0], [60.0, 0.0]]",
        "mission.target_speed=10.0",
    ],
    "fine": [SHORT, "run.record_interval=0.5", "run.seed=3"],  # the second run of two
}


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    """One page per scenario, and one with two runs ("2d" and "fine") on one clock."""
    folder = tmp_path_factory.mktemp("pages")
    trajs = {name: simulate(load_scenario("tiny", sets)) for name, sets in SCENARIOS.items()}
    out = {name: write_page([(traj, name)], folder / f"{name}.html") for name, traj in
           trajs.items()}  # fmt: skip
    out["two"] = write_page([(trajs["2d"], "2d"), (trajs["fine"], "fine")], folder / "two.html")
    return out


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=CHROMIUM)
        yield chromium
        chromium.close()


class Page:
    """A viewer page open in the browser, with its console errors and its data."""

    def __init__(self, browser, path):
        self.errors: list[str] = []
        self.page = browser.new_page(viewport={"width": 1100, "height": 800})
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else 0)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(path.as_uri())
        self.page.wait_for_function("window.skyflock && window.skyflock.ready")
        self.doc = read_document(path)

    def js(self, code, arg=None):
        return self.page.evaluate(code, arg)

    def settle(self):
        """Wait two animation frames, so that a change is drawn."""
        self.js("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")

    def set_range(self, selector, value):
        self.page.eval_on_selector(
            selector, "(el, v) => { el.value = v; el.dispatchEvent(new Event('input')); }", value
        )
        self.settle()

    def choose(self, selector, value):
        self.page.select_option(selector, value)
        self.settle()

    def positions(self, run, k):
        """Positions (N, D) in m at record k, as stored in the page."""
        return payload.unblob(self.doc["runs"][run]["arrays"]["pos"])[k]

    def screen(self, run, panel, point):
        return self.js("([r, p, x]) => window.skyflock.worldToPixel(r, p, ...x)",
                       [run, panel, [float(v) for v in point]])  # fmt: skip

    def pixel(self, run, panel, px):
        return self.js("([r, p, x]) => window.skyflock.pixel(r, p, x[0], x[1])", [run, panel, px])

    def frame(self):
        return self.js("window.skyflock.frame()")

    def close(self):
        self.page.close()


@pytest.fixture
def open_page(browser):
    opened = []

    def make(path):
        opened.append(Page(browser, path))
        return opened[-1]

    yield make
    for p in opened:
        p.close()


def empty_spot(screen_points: np.ndarray, size: tuple[float, float], clear: float = 40.0):
    """A screen point at least ``clear`` px from every given point, away from the edges."""
    for x in np.linspace(60, size[0] - 60, 25):
        for y in np.linspace(60, size[1] - 60, 25):
            if np.min(np.hypot(*(screen_points - [x, y]).T)) > clear:
                return [float(x), float(y)]
    raise AssertionError("no empty spot found")


def drone_pixels(view: Page, run: int, panel: str, k: int) -> tuple[np.ndarray, list]:
    """Screen points (device px) of every drone at record k and the canvas pixels there."""
    points, pixels = view.js(
        """([r, p, pos]) => {
            const pts = pos.map((x) => window.skyflock.worldToPixel(r, p, ...x));
            return [pts, pts.map((q) => window.skyflock.pixel(r, p, q[0], q[1]))];
        }""",
        [run, panel, view.positions(run, k).tolist()],
    )
    return np.array(points), pixels


# --- loading --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["2d", "3d", "no_arena", "target"])
def test_page_loads_without_console_errors(pages, open_page, name):
    view = open_page(pages[name])
    view.set_range("#slider", 3.0)
    view.choose("#color-by", "cluster")
    view.page.check("#links")
    view.settle()
    assert view.errors == []
    canvases = view.js("document.querySelectorAll('#views canvas').length")
    assert canvases == (2 if name == "3d" else 1)
    assert view.frame()["records"] == [3]


def test_target_is_drawn_at_its_recorded_place(pages, open_page):
    view = open_page(pages["target"])
    view.set_range("#slider", 4.0)
    target = view.doc["runs"][0]["target"][4]
    r, g, b, _ = view.pixel(0, "top", view.screen(0, "top", target))
    assert r > 200 and g < 80 and b < 80  # the red star


# --- drones where the file says --------------------------------------------------------------


@pytest.mark.parametrize(("name", "panel"), [("2d", "top"), ("3d", "top"), ("3d", "side")])
def test_drones_are_drawn_where_the_file_says(pages, open_page, name, panel):
    view = open_page(pages[name])
    view.set_range("#trail", 0)
    view.set_range("#slider", 5.0)
    points, pixels = drone_pixels(view, 0, panel, 5)
    assert all(p != WHITE for p in pixels), pixels
    size = view.js("p => { const c = document.getElementById(window.skyflock.canvasId(0, p)); "
                   "return [c.width, c.height]; }", panel)  # fmt: skip
    assert view.pixel(0, panel, empty_spot(points, size)) == WHITE
    # and at record 0 they are elsewhere: some of those pixels are now empty
    view.set_range("#slider", 0.0)
    _, later = drone_pixels(view, 0, panel, 5)  # record 5's places, record 0 on screen
    assert sum(p == WHITE for p in later) >= len(later) // 2


def test_many_drone_mode_draws_the_same_places(pages, open_page):
    view = open_page(pages["2d"])
    view.set_range("#trail", 0)
    view.js("window.skyflock.state.raster = 'on'")
    view.set_range("#slider", 2.0)
    _, pixels = drone_pixels(view, 0, "top", 2)
    assert all(p != WHITE for p in pixels), pixels
    assert view.errors == []


def test_zoom_keeps_the_transform_and_the_drawing_together(pages, open_page):
    view = open_page(pages["2d"])
    view.set_range("#trail", 0)
    view.set_range("#slider", 2.0)
    before = view.screen(0, "top", view.positions(0, 2)[0])
    box = view.page.locator("#view-0-top").bounding_box()
    view.page.mouse.move(box["x"] + box["width"] / 3, box["y"] + box["height"] / 3)
    view.page.mouse.wheel(0, -400)  # zoom in
    view.settle()
    points, pixels = drone_pixels(view, 0, "top", 2)
    assert points[0].tolist() != before
    inside = [p for q, p in zip(points, pixels, strict=True)
              if 0 <= q[0] < box["width"] and 0 <= q[1] < box["height"]]  # fmt: skip
    assert inside and all(p != WHITE for p in inside)


def test_hover_names_the_drone(pages, open_page):
    view = open_page(pages["2d"])
    view.set_range("#slider", 2.0)
    x, y = view.screen(0, "top", view.positions(0, 2)[4])
    box = view.page.locator("#view-0-top").bounding_box()
    view.page.mouse.move(box["x"] + x, box["y"] + y)  # device pixel ratio 1 here
    view.settle()
    text = view.page.locator("#tooltip").inner_text()
    assert "drone 4" in text and "m/s" in text and "neighbours within 100 m" in text


# --- the player -------------------------------------------------------------------------------


def test_slider_and_play_change_the_frame(pages, open_page):
    view = open_page(pages["2d"])
    view.set_range("#slider", 2.0)
    assert view.frame()["records"] == [2]
    view.page.click("#step-fwd")
    view.settle()
    assert view.frame()["records"] == [3] and view.frame()["t"] == 3.0
    view.page.select_option("#speed", "1")  # the run's last 3 s take 3 s: it is still playing
    view.page.click("#play")
    assert view.frame()["playing"]
    view.page.wait_for_timeout(300)
    playing = view.frame()
    assert playing["playing"] and playing["t"] > 3.0
    view.page.click("#play")  # pause
    view.settle()
    paused = view.frame()
    view.page.wait_for_timeout(150)
    assert not paused["playing"] and view.frame()["t"] == paused["t"]


def test_colour_by_changes_the_drone_pixels(pages, open_page):
    view = open_page(pages["2d"])
    view.set_range("#trail", 0)
    view.set_range("#slider", 4.0)
    _, by_speed = drone_pixels(view, 0, "top", 4)
    view.choose("#color-by", "status")
    _, by_status = drone_pixels(view, 0, "top", 4)
    assert all(p == STATUS_FLYING for p in by_status), by_status  # all flying: one colour
    assert all(p != q for p, q in zip(by_speed, by_status, strict=True))


def link_midpoint(view: Page, k: int) -> list[float]:
    """The screen midpoint of a pair within range at record k, clear of every drone."""
    pos = view.positions(0, k)
    points, _ = drone_pixels(view, 0, "top", k)
    for i in range(len(pos)):
        for j in range(i + 1, len(pos)):
            if np.linalg.norm(pos[i] - pos[j]) < view.doc["runs"][0]["comms_range"]:
                m = (points[i] + points[j]) / 2
                if np.min(np.hypot(*(points - m).T)) > 15:
                    return m.tolist()
    raise AssertionError("no pair with a clear midpoint")


@pytest.mark.parametrize("raster", ["off", "on"])
def test_links_appear_when_switched_on(pages, open_page, raster):
    view = open_page(pages["2d"])
    view.js(f"window.skyflock.state.raster = '{raster}'")  # on: the many-drone drawing
    view.set_range("#trail", 0)
    view.set_range("#slider", 5.0)
    mid = link_midpoint(view, 5)
    assert view.pixel(0, "top", mid) == WHITE
    view.page.check("#links")
    view.settle()
    assert view.pixel(0, "top", mid) != WHITE
    assert view.errors == []


def test_two_runs_play_on_one_clock(pages, open_page):
    view = open_page(pages["two"])
    view.set_range("#trail", 0)
    assert view.js("document.querySelectorAll('#views canvas').length") == 2
    view.set_range("#slider", 3.0)
    assert view.frame()["records"] == [3, 6]  # records every 1 s and every 0.5 s
    for run, k in ((0, 3), (1, 6)):
        _, pixels = drone_pixels(view, run, "top", k)
        assert all(p != WHITE for p in pixels)
    view.page.select_option("#speed", "1")
    view.page.click("#play")
    view.page.wait_for_timeout(400)
    view.js("window.skyflock.pause()")  # (the button would restart a run that reached its end)
    view.settle()
    frame = view.frame()
    t = frame["t"]
    assert t > 3.0
    expected = [int(np.searchsorted(np.asarray(r["time"]), t + 1e-9) - 1) for r in
                view.doc["runs"]]  # fmt: skip
    assert frame["records"] == expected
    assert view.errors == []


def test_a_page_written_by_another_tool(tmp_path, open_page):
    """The documented format with float32 positions, no series and no skyflock run."""
    from skyflock.viewer.page import render

    pos = np.array([[[0.0, 0.0], [10.0, 0.0]], [[0.0, 5.0], [10.0, 5.0]]])
    vel = np.array([[[0.0, 1.0], [0.0, 1.0]]] * 2)
    run = {"name": "hand-made", "dims": 2, "agents": 2, "records": 2, "time": [0.0, 5.0],
           "complete": True, "seed": 0, "controller": "none", "speed_max": 1.0,
           "scenario": "", "arena": {"shape": "none", "size": 1.0}, "period": 0.0,
           "obstacles": [], "mission": {"kind": "none", "target": [0, 0], "radius": 0,
                                        "waypoints": []},
           "target": None, "comms_range": 3.0, "faults": {"agents": [], "start": 0.0},
           "series": []}  # fmt: skip
    run["arrays"] = {"pos": payload.blob(pos, "float32"), "vel": payload.blob(vel, "float32"),
                     "status": payload.blob(np.zeros((2, 2)), "uint8"),
                     "cluster": payload.blob(np.zeros((2, 2)), "uint16")}  # fmt: skip
    path = tmp_path / "hand.html"
    path.write_text(render(payload.document([run]), "hand-made"))
    view = open_page(path)
    view.set_range("#slider", 5.0)
    points, pixels = drone_pixels(view, 0, "top", 1)
    assert all(p != WHITE for p in pixels)
    assert view.pixel(0, "top", list(points.mean(axis=0))) == WHITE  # between the two
    assert view.errors == []


def test_clicking_the_series_moves_the_clock(pages, open_page):
    view = open_page(pages["2d"])
    box = view.page.locator("#series").bounding_box()
    left, right = 190, 14  # the plot area's margins in the page (SERIES_LEFT, SERIES_RIGHT)
    x = left + (box["width"] - left - right) * 4.0 / 6.0  # t = 4 s of 0..6 s
    view.page.mouse.click(box["x"] + x, box["y"] + 20)
    view.settle()
    assert abs(view.frame()["t"] - 4.0) < 0.05


def test_follow_keeps_the_centroid_in_the_middle(pages, open_page):
    view = open_page(pages["no_arena"])
    view.page.check("#follow")
    view.set_range("#slider", 6.0)
    pos = view.positions(0, 6)
    centre = view.screen(0, "top", pos.mean(axis=0))
    size = view.js("(() => { const c = document.getElementById('view-0-top'); "
                   "return [c.width, c.height]; })()")  # fmt: skip
    np.testing.assert_allclose(centre, [size[0] / 2, size[1] / 2], atol=1.0)
