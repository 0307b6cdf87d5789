"""The viewer page in a real browser: headless Chromium (the Debian package) driven by
Playwright with the system browser; no browser is downloaded.

Chromium is launched with ``--enable-unsafe-swiftshader``: without a GPU its WebGL 2 is
SwiftShader (software, through ANGLE), which this Chromium gives in headless mode without
the flag too, but later versions only with it. Without Playwright or Chromium the whole
module is skipped with one line saying which is missing (``.ci/run`` installs Chromium when
it runs as root).
"""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.viewer import payload
from skyflock.viewer.page import read_document, render, write_page

CHROMIUM_ARGS = ["--enable-unsafe-swiftshader"]  # WebGL in headless mode without a GPU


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
    "fine": ["run.duration=4", "run.record_interval=0.5", "run.seed=3"],  # the second of two
    "battery": [
        SHORT,
        'vehicle.power_model="rotary_wing"',
        "vehicle.battery_energy=2000",
        "vehicle.battery_reserve=100",
    ],
    "clusters": [SHORT, "comms.range=25"],
    "faults": [SHORT, "faults.agents=[0, 3, 5]", "faults.start=3", "faults.multiplicative=0.5"],
    "lossy": [
        SHORT,
        'comms.link="lossy"',
        "comms.loss_probability=0.7",
        "comms.loss_range=60",
        'run.record_links="lists"',
    ],
    "paper": [
        SHORT,
        "arena.size=5000",
        'mission.kind="target"',
        "mission.target=[1500.0, 1000.0]",
        "mission.radius=100",
    ],
}
# the page's colours (viewer.js)
STATUS_FLYING = (31, 119, 180)
CLUSTER_RGB = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
               (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207)]  # fmt: skip
FAULT_RGB = [(31, 119, 180), (240, 160, 160), (214, 39, 40)]
VIRIDIS = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)]
RDYLGN = [(215, 48, 39), (252, 141, 89), (254, 224, 139), (145, 207, 96), (26, 152, 80)]


def ramp(stops, x: float) -> np.ndarray:
    """The page's colour maps: linear between the stops, in 256 steps."""
    s = round(min(max(x, 0.0), 1.0) * 255) / 255 * (len(stops) - 1)
    i = min(int(s), len(stops) - 2)
    return np.round(np.array(stops[i]) + (s - i) * (np.array(stops[i + 1]) - stops[i]))


@pytest.fixture(scope="module")
def trajs():
    return {name: simulate(load_scenario("tiny", sets)) for name, sets in SCENARIOS.items()}


@pytest.fixture(scope="module")
def pages(tmp_path_factory, trajs):
    """One page per scenario, one with two runs ("2d" and "fine") on one clock, and one of
    20 000 drones written by hand."""
    folder = tmp_path_factory.mktemp("pages")
    out = {name: write_page([(traj, name)], folder / f"{name}.html") for name, traj in
           trajs.items()}  # fmt: skip
    out["two"] = write_page([(trajs["2d"], "2d"), (trajs["fine"], "fine")], folder / "two.html")
    out["big"] = big_page(folder / "big.html")
    return out


def big_page(path, n=20_000, t=3):
    """20 000 drones flying east in a 4 km square (random places, three records)."""
    rng = np.random.default_rng(5)
    start = rng.uniform(-2000, 2000, size=(n, 2))
    pos = np.stack([start + np.array([10.0 * k, 0.0]) for k in range(t)])
    vel = np.broadcast_to([10.0, 0.0], pos.shape)
    centre, half = payload.box(pos)
    run = hand_run("20 000 drones", pos, vel, comms_range=40.0)
    run["arrays"]["pos"] = payload.blob(payload.quantise(pos, centre, half), "int16", centre,
                                        half / payload.INT16_MAX, ("delta", "deflate"))  # fmt: skip
    path.write_text(render(payload.document([run]), "big"))
    return path


def hand_run(name, pos, vel, comms_range=3.0):
    """A run object written by hand (docs/viewer.md), float32 arrays, no series."""
    t, n, _ = pos.shape
    run = {"name": name, "dims": 2, "agents": n, "records": t, "time": [float(k) for k in range(t)],
           "complete": True, "seed": 0, "controller": "none", "speed_max": 10.0,
           "scenario": "", "arena": {"shape": "none", "size": 1.0}, "period": 0.0,
           "obstacles": [], "mission": {"kind": "none", "target": [0, 0], "radius": 0,
                                        "waypoints": []},
           "target": None, "comms_range": comms_range, "faults": {"agents": [], "start": 0.0},
           "series": []}  # fmt: skip
    run["arrays"] = {"pos": payload.blob(pos, "float32"), "vel": payload.blob(vel, "float32"),
                     "status": payload.blob(np.zeros((t, n)), "uint8")}  # fmt: skip
    return run


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


class Page:
    """A viewer page open in the browser, with its console errors and its data."""

    def __init__(self, browser, path, size=(1100, 800)):
        self.errors: list[str] = []
        self.page = browser.new_page(viewport={"width": size[0], "height": size[1]})
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else 0)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(path.as_uri())
        self.page.wait_for_function("window.skyflock && window.skyflock.ready", timeout=60_000)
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

    def size(self, panel="top"):
        return self.js("p => { const c = document.getElementById(window.skyflock.canvasId(0, p)); "
                       "return [c.width, c.height]; }", panel)  # fmt: skip

    def close(self):
        self.page.close()


@pytest.fixture
def open_page(browser):
    opened = []

    def make(path, size=(1100, 800)):
        opened.append(Page(browser, path, size))
        return opened[-1]

    yield make
    for p in opened:
        p.close()


def empty_spot(screen_points: np.ndarray, size, clear: float = 40.0):
    """A screen point at least ``clear`` px from every given point, away from the edges."""
    for x in np.linspace(60, size[0] - 60, 25):
        for y in np.linspace(60, size[1] - 60, 25):
            if np.min(np.hypot(*(screen_points - [x, y]).T)) > clear:
                return [float(x), float(y)]
    raise AssertionError("no empty spot found")


def drone_pixels(view: Page, run: int, panel: str, k: int) -> tuple[np.ndarray, list]:
    """Screen points (device px) of every drone at record k and the pixels there (one
    frame: the page is drawn once and read)."""
    points, pixels = view.js(
        """([r, p, pos]) => {
            const pts = pos.map((x) => window.skyflock.worldToPixel(r, p, ...x));
            return [pts, window.skyflock.pixels(r, p, pts)];
        }""",
        [run, panel, view.positions(run, k).tolist()],
    )
    return np.array(points), pixels


def close_to(pixel, rgb, tol=4) -> bool:
    return bool(np.all(np.abs(np.asarray(pixel[:3]) - np.asarray(rgb)) <= tol))


# --- loading --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["2d", "3d", "no_arena", "target"])
def test_page_loads_without_console_errors(pages, open_page, name):
    view = open_page(pages[name])
    view.set_range("#slider", 3.0)
    view.choose("#color-by", "cluster")
    view.choose("#links", "range")
    view.page.check("#follow")
    view.settle()
    assert view.errors == []
    panels = view.js("window.skyflock.panels(0)")
    assert panels == (["3d", "top", "side"] if name == "3d" else ["top"])
    assert view.js("document.querySelectorAll('#views canvas.gl').length") == len(panels)
    assert view.frame()["records"] == [3]


def test_a_3d_run_opens_in_a_3d_webgl_view(pages, open_page):
    view = open_page(pages["3d"])
    for panel in ("3d", "top", "side"):
        gl = view.js("p => window.skyflock.gl(0, p)", panel)
        assert gl["webgl2"] and gl["version"].startswith("WebGL 2"), gl
    cam = view.js("window.skyflock.camera(0, '3d')")
    assert {"yaw", "pitch", "dist", "target"} <= set(cam)  # a perspective orbit camera
    # dragging orbits the 3-D view and leaves the projections alone
    top_before = view.js("window.skyflock.camera(0, 'top')")
    box = view.page.locator("#view-0-3d").bounding_box()
    view.page.mouse.move(box["x"] + 200, box["y"] + 200)
    view.page.mouse.down()
    view.page.mouse.move(box["x"] + 260, box["y"] + 230, steps=4)
    view.page.mouse.up()
    view.settle()
    after = view.js("window.skyflock.camera(0, '3d')")
    assert after["yaw"] != cam["yaw"] and after["pitch"] != cam["pitch"]
    assert view.js("window.skyflock.camera(0, 'top')") == top_before
    ticks = view.js("window.skyflock.ticks(0, '3d')")
    assert {t["axis"] for t in ticks} == {"x", "y", "z"}  # the ground grid's and the z axis
    assert view.errors == []


def test_the_projections_fit_their_own_extent(pages, open_page):
    """The top view fits x-y and the side view x-z, each with its own zoom (the 3-D run's
    vertical spread does not shrink the top view)."""
    view = open_page(pages["3d"])
    for panel, axes in (("top", (0, 1)), ("side", (0, 2))):
        w, h = view.size(panel)
        span = np.ptp(view.positions(0, slice(None)).reshape(-1, 3)[:, axes], axis=0)
        scale = view.js("p => window.skyflock.camera(0, p).scale", panel)
        assert scale == pytest.approx(min(0.9 * w / span[0], 0.9 * (h - 18) / span[1]), rel=0.05)


def test_target_and_its_radius_are_drawn(pages, open_page):
    view = open_page(pages["target"])
    view.set_range("#trail", 0)
    view.set_range("#slider", 4.0)
    target = view.doc["runs"][0]["target"][4]
    assert close_to(view.pixel(0, "top", view.screen(0, "top", target)), (214, 39, 40), 30)


# --- drones where the file says --------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "panel"), [("2d", "top"), ("3d", "top"), ("3d", "side"), ("3d", "3d")]
)
def test_drones_are_drawn_where_the_file_says(pages, open_page, name, panel):
    view = open_page(pages[name])
    view.set_range("#trail", 0)
    view.set_range("#slider", 5.0)
    points, pixels = drone_pixels(view, 0, panel, 5)
    assert all(p != WHITE for p in pixels), pixels
    assert view.pixel(0, panel, empty_spot(points, view.size(panel))) == WHITE
    # and at record 0 they are elsewhere: some of those pixels are now empty
    view.set_range("#slider", 0.0)
    _, later = drone_pixels(view, 0, panel, 5)  # record 5's places, record 0 on screen
    assert sum(p == WHITE for p in later) >= len(later) // 2


def test_the_density_draws_the_same_places(pages, open_page):
    view = open_page(pages["2d"])
    view.set_range("#trail", 0)
    view.choose("#drawing", "density")
    view.set_range("#slider", 2.0)
    assert view.js("window.skyflock.drawn(0, 'top').drones") == "density"
    points, pixels = drone_pixels(view, 0, "top", 2)
    assert all(p != WHITE for p in pixels), pixels
    assert view.pixel(0, "top", empty_spot(points, view.size())) == WHITE
    assert view.errors == []


def test_a_large_run_is_a_density_at_fit_and_drones_when_zoomed_in(pages, open_page):
    view = open_page(pages["big"])
    gl = view.js("window.skyflock.gl(0, 'top')")
    assert gl["webgl2"], gl
    drawn = view.js("window.skyflock.drawn(0, 'top')")
    assert drawn["drones"] == "density" and drawn["spacing"] < 6, drawn
    assert "density of flying drones" in view.page.locator(".panel-top .notes").inner_text()
    _, pixels = drone_pixels(view, 0, "top", 0)
    assert sum(p != WHITE for p in pixels) == len(pixels)
    box = view.page.locator("#view-0-top").bounding_box()
    view.page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    for _ in range(4):
        view.page.mouse.wheel(0, -500)  # zoom in
    view.settle()
    drawn = view.js("window.skyflock.drawn(0, 'top')")
    assert drawn["drones"] == "arrows" and drawn["spacing"] >= 6, drawn
    points, pixels = drone_pixels(view, 0, "top", 0)
    w, h = view.size()
    inside = [p for q, p in zip(points, pixels, strict=True)
              if 8 < q[0] < w - 8 and 8 < q[1] < h - 8]  # fmt: skip
    assert inside and all(p != WHITE for p in inside)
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
    view = open_page(pages["battery"])
    view.set_range("#slider", 0.0)
    x, y = view.screen(0, "top", view.positions(0, 0)[4])
    box = view.page.locator("#view-0-top").bounding_box()
    view.page.mouse.move(box["x"] + x, box["y"] + y)  # device pixel ratio 1 here
    view.settle()
    text = view.page.locator("#tooltip").inner_text()
    assert "drone 4" in text and "m/s" in text and "neighbours within 100 m" in text
    assert "battery 100 %" in text  # a fraction, not 0-255


# --- axes -------------------------------------------------------------------------------------


def test_axes_have_tick_labels_in_metres_that_follow_the_zoom(pages, open_page):
    view = open_page(pages["2d"])
    ticks = view.js("window.skyflock.ticks(0, 'top')")
    xs = [t for t in ticks if t["axis"] == "x"]
    ys = [t for t in ticks if t["axis"] == "y"]
    assert len(xs) >= 3 and len(ys) >= 3
    assert all(float(t["text"].replace(",", "")) == pytest.approx(t["value"]) for t in ticks)
    step = xs[1]["value"] - xs[0]["value"]
    # the labels are drawn: dark pixels at the first x tick label's place
    x_px = view.screen(0, "top", [xs[1]["value"], 0.0])[0]
    h = view.size()[1]
    dark = [
        view.pixel(0, "top", [x_px + dx, h - 11 + dy]) for dx in range(-6, 7) for dy in (-2, 0, 2)
    ]
    assert any(sum(p[:3]) < 500 for p in dark)
    # each y label is above its tick, not beside it (where the tick would read as a minus)
    for t in ys:
        y_px = view.screen(0, "top", [0.0, t["value"]])[1]
        if 44 < y_px < h - 24:
            above = [view.pixel(0, "top", [x, y_px - dy]) for x in range(3, 20) for dy in (3, 5)]
            beside = [view.pixel(0, "top", [x, y_px]) for x in range(7, 30)]
            assert any(sum(p[:3]) < 500 for p in above), t
            assert all(sum(p[:3]) >= 500 for p in beside), t
    box = view.page.locator("#view-0-top").bounding_box()
    view.page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    view.page.mouse.wheel(0, -1200)
    view.settle()
    zoomed = [t for t in view.js("window.skyflock.ticks(0, 'top')") if t["axis"] == "x"]
    assert zoomed[1]["value"] - zoomed[0]["value"] < step
    view.page.uncheck("#grid")
    view.settle()
    assert view.errors == []


def test_time_series_have_ticks_fixed_ranges_and_one_format(pages, open_page):
    view = open_page(pages["2d"])
    info = view.js("window.skyflock.series()")
    assert info["time"][:4] == ["0", "1", "2", "3"] or len(info["time"]) >= 3
    rows = {r["key"]: r for r in info["rows"]}
    assert (rows["link_success"]["lo"], rows["link_success"]["hi"]) == (0, 1)
    assert (rows["n_active"]["lo"], rows["n_active"]["hi"]) == (0, 12)  # constant: 0 to N
    assert rows["phi_vel"]["lo"] == 0
    assert all(len({len(t.partition(".")[2]) for t in r["ticks"]}) == 1 for r in info["rows"])
    view.set_range("#slider", 0.0)
    values = view.page.locator("#series-box .series-values span").all_inner_texts()
    assert "\u2013" not in values  # link success at t = 0: its first interval, not a dash
    assert any("over 0\u20131 s" in v for v in values)
    assert view.page.locator("#series-box .cursor-time").inner_text() == "t = 0.0 s"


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


# --- colours: every mode read back from the drones' pixels ------------------------------------


def expected_colours(view: Page, trajs, name: str, mode: str, k: int) -> list:
    run = view.doc["runs"][0]
    n = run["agents"]
    if mode == "speed":
        vel = payload.unblob(run["arrays"]["vel"])[k]
        return [ramp(VIRIDIS, np.linalg.norm(v) / run["speed_max"]) for v in vel]
    if mode == "status":
        return [STATUS_FLYING] * n
    if mode == "cluster":
        traj = trajs[name]
        pos, active = view.positions(0, slice(k, k + 1)), traj.active.values[k : k + 1]
        labels = payload.cluster_labels(pos, active, run["comms_range"], 0.0)[0]
        return [CLUSTER_RGB[label % len(CLUSTER_RGB)] for label in labels]
    if mode == "fault":
        on = run["time"][k] >= run["faults"]["start"]
        return [
            FAULT_RGB[(2 if on else 1) if i in run["faults"]["agents"] else 0] for i in range(n)
        ]
    left = payload.unblob(run["arrays"]["battery"])[k]
    return [ramp(RDYLGN, v) for v in left]


@pytest.mark.parametrize(
    ("name", "mode", "k"),
    [("2d", "speed", 4), ("2d", "status", 4), ("clusters", "cluster", 4), ("faults", "fault", 1),
     ("faults", "fault", 5), ("battery", "battery", 0), ("battery", "battery", 6)],
)  # fmt: skip
def test_colour_by_paints_each_drone_its_colour(pages, trajs, open_page, name, mode, k):
    view = open_page(pages[name])
    view.set_range("#trail", 0)
    view.choose("#color-by", mode)
    view.set_range("#slider", float(k))
    _, pixels = drone_pixels(view, 0, "top", k)
    want = expected_colours(view, trajs, name, mode, k)
    pairs = enumerate(zip(pixels, want, strict=True))
    wrong = [(i, p, list(w)) for i, (p, w) in pairs if not close_to(p, w)]
    assert len(wrong) <= 1, wrong  # (one drone may lie under another's arrow)
    if mode == "battery" and k == 0:  # full at the start: all green, none red
        assert all(close_to(p, RDYLGN[-1]) for p in pixels), pixels
    if mode == "cluster":
        assert len({tuple(w) for w in want}) > 1  # several clusters: the check can fail
    assert view.errors == []


def test_clusters_in_the_page_are_the_metrics_clusters(pages, open_page):
    view = open_page(pages["clusters"])
    view.choose("#color-by", "cluster")
    series = next(s for s in view.doc["runs"][0]["series"] if s["key"] == "n_clusters")
    for k, t in enumerate(view.doc["runs"][0]["time"]):
        view.set_range("#slider", t)
        assert view.js("window.skyflock.clusters(0).count") == series["values"][k]
    legend = view.page.locator("#legend-now").inner_text()
    assert f"{series['values'][-1]:.0f} clusters at t = 6.0 s" in legend


def test_the_legend_shows_only_what_the_run_has(pages, open_page):
    view = open_page(pages["2d"])
    text = view.page.locator("#legend").inner_text()
    assert "landed" not in text and "crashed" not in text and "target" not in text
    view = open_page(pages["target"])
    assert "target" in view.page.locator("#legend").inner_text()


# --- links ------------------------------------------------------------------------------------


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


@pytest.mark.parametrize("lines", ["gl", "pixels"])
def test_links_appear_when_switched_on(pages, open_page, lines):
    view = open_page(pages["2d"])
    view.js(f"window.skyflock.state.lines = '{lines}'")  # WebGL, or the page's own pixels
    view.set_range("#trail", 0)
    view.page.uncheck("#grid")
    view.set_range("#slider", 5.0)
    mid = link_midpoint(view, 5)
    assert view.pixel(0, "top", mid) == WHITE
    view.choose("#links", "range")
    r, g, b, _ = view.pixel(0, "top", mid)
    assert r == g == b < 250  # grey: no cluster colour is the links' colour
    assert view.js("window.skyflock.drawn(0, 'top').links.pixels") == (lines == "pixels")
    assert "disk graph" in view.page.locator("#legend").inner_text()
    assert view.errors == []


@pytest.mark.parametrize("lines", ["gl", "pixels"])
def test_trails_are_drawn_where_the_drones_were(pages, open_page, lines):
    view = open_page(pages["2d"])
    view.js(f"window.skyflock.state.lines = '{lines}'")
    view.page.uncheck("#grid")
    view.set_range("#trail", 5)
    view.set_range("#slider", 5.0)
    now, _ = drone_pixels(view, 0, "top", 5)
    then = np.array([view.screen(0, "top", x) for x in view.positions(0, 3)])
    before = np.array([view.screen(0, "top", x) for x in view.positions(0, 2)])
    mids = (then + before) / 2  # on each drone's trail from record 2 to 3
    clear = [m.tolist() for m in mids if np.min(np.hypot(*(now - m).T)) > 12]
    assert clear
    around = [[x + dx, y + dy] for x, y in clear for dx in (-1, 0, 1) for dy in (-1, 0, 1)]
    got = view.js("([pts]) => window.skyflock.pixels(0, 'top', pts)", [around])
    for m in range(len(clear)):
        near_mid = got[9 * m : 9 * m + 9]
        assert any(p[2] > p[0] and p != WHITE for p in near_mid), near_mid  # bluish grey
    view.set_range("#trail", 0)
    got = view.js("([pts]) => window.skyflock.pixels(0, 'top', pts)", [[clear[0]]])
    assert got == [WHITE]
    assert view.errors == []


def test_links_found_ahead_while_playing_are_the_pairs_within_range(pages, open_page):
    """While playing, the next record's pairs are found by a worker; they are the pairs of
    drones within range, as found on the page's own thread."""
    view = open_page(pages["2d"])
    view.choose("#links", "range")
    view.page.select_option("#speed", "1")
    view.page.click("#play")
    view.page.wait_for_timeout(2500)
    view.page.click("#play")  # pause
    view.settle()
    k = view.js("window.skyflock.runs[0].kNear")
    drawn = view.js("window.skyflock.drawn(0, 'top').links")
    assert drawn["worker"], drawn  # found ahead, off the page's thread
    pos, r = view.positions(0, k), view.doc["runs"][0]["comms_range"]
    dist = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    assert drawn["total"] == np.count_nonzero(np.triu(dist < r, 1)) > 0
    assert view.errors == []


def test_very_many_links_are_counted_ahead_as_pixels(pages, open_page):
    """20 000 drones, about 60 000 pairs within range: their lines are counted into pixels,
    by the worker ahead while playing; every pair is counted and the links are drawn grey
    where no drone is."""
    view = open_page(pages["big"])
    view.choose("#links", "range")
    view.choose("#drawing", "density")
    view.js("window.skyflock.runs[0].panels[0].cam.scale *= 8; window.skyflock.state.dirty = true")
    view.page.select_option("#speed", "0.5")  # 2 s a record: time for the worker under load
    view.page.click("#play")
    view.page.wait_for_function("!window.skyflock.frame().playing", timeout=60_000)  # the end
    view.settle()
    k = view.js("window.skyflock.runs[0].kNear")
    drawn = view.js("window.skyflock.drawn(0, 'top').links")
    pos, r = view.positions(0, k), view.doc["runs"][0]["comms_range"]
    from scipy.spatial import cKDTree

    pairs = cKDTree(pos).query_pairs(r, output_type="ndarray")
    assert drawn["pixels"] and drawn["worker"] and k > 0, drawn
    assert drawn["total"] == len(pairs) > 20_000
    points, _ = drone_pixels(view, 0, "top", k)
    mids = (points[pairs[:, 0]] + points[pairs[:, 1]]) / 2
    near = cKDTree(points).query(mids)[0]
    w, h = view.size()
    on = (mids[:, 0] > 5) & (mids[:, 0] < w - 5) & (mids[:, 1] > 5) & (mids[:, 1] < h - 5)
    clear = mids[(near > 4) & on][:20].tolist()  # not in a drone's density cell (2 x 2 px)
    assert clear
    around = [[x + dx, y + dy] for x, y in clear for dx in (-1, 0, 1) for dy in (-1, 0, 1)]
    got = view.js("([pts]) => window.skyflock.pixels(0, 'top', pts)", [around])
    for m in range(len(clear)):  # a line 1 px wide through (or beside) its midpoint
        near_mid = got[9 * m : 9 * m + 9]
        assert any(r_ == g == b < 255 for r_, g, b, _ in near_mid), near_mid
    assert view.errors == []


def test_delivered_links_are_the_recorded_ones(pages, trajs, open_page):
    from skyflock.record import links

    view = open_page(pages["lossy"])
    view.set_range("#slider", 4.0)
    view.choose("#links", "delivered")
    traj = trajs["lossy"]
    counts = traj.links_heard.values
    who = links.split(counts, traj.links_from.values)[4]
    receivers = np.repeat(np.arange(12), counts[4])
    pairs = {(min(i, j), max(i, j)) for i, j in zip(receivers, who, strict=True)}
    drawn = view.js("window.skyflock.drawn(0, 'top').links")
    assert drawn["total"] == len(pairs) > 0
    assert "delivered at the last refresh" in view.page.locator("#legend").inner_text()
    view.choose("#links", "range")
    assert view.js("window.skyflock.drawn(0, 'top').links.total") > len(pairs)  # some failed
    assert view.errors == []


# --- two runs, the paper's scale, small screens ------------------------------------------------


def test_two_runs_play_on_one_clock(pages, open_page):
    view = open_page(pages["two"])
    view.set_range("#trail", 0)
    assert view.js("document.querySelectorAll('#views canvas.gl').length") == 2
    view.set_range("#slider", 3.0)
    assert view.frame()["records"] == [3, 6]  # records every 1 s and every 0.5 s
    for run, k in ((0, 3), (1, 6)):
        _, pixels = drone_pixels(view, run, "top", k)
        assert all(p != WHITE for p in pixels)
    assert view.page.locator(".panel .ended").evaluate_all("es => es.map(e => e.hidden)") == [
        True,
        True,
    ]
    view.set_range("#slider", 5.0)  # the second run ended at 4 s
    ended = view.page.locator(".run:nth-child(2) .ended")
    assert ended.is_visible() and ended.inner_text() == "ended at t = 4.0 s"
    assert not view.page.locator(".run:nth-child(1) .ended").is_visible()
    # the scenario keys that differ come first in the scenario tab
    view.page.click("#tabs [data-tab='scenario']")
    rows = view.page.locator("table.diff tr td:first-child").all_inner_texts()
    assert rows == ["run.duration", "run.record_interval", "run.seed"]
    assert view.errors == []


def test_a_page_written_by_another_tool(tmp_path, open_page):
    """The documented format with float32 positions, no series and no skyflock run."""
    pos = np.array([[[0.0, 0.0], [10.0, 0.0]], [[0.0, 5.0], [10.0, 5.0]]])
    vel = np.array([[[0.0, 1.0], [0.0, 1.0]]] * 2)
    run = hand_run("hand-made", pos, vel)
    path = tmp_path / "hand.html"
    path.write_text(render(payload.document([run]), "hand-made"))
    view = open_page(path)
    view.set_range("#slider", 1.0)
    points, pixels = drone_pixels(view, 0, "top", 1)
    assert all(p != WHITE for p in pixels)
    assert view.pixel(0, "top", list(points.mean(axis=0))) == WHITE  # between the two
    assert view.errors == []


def test_clicking_the_series_moves_the_clock(pages, open_page):
    view = open_page(pages["2d"])
    box = view.page.locator("#series").bounding_box()
    left, right = 46, 10  # the plot area's margins (SERIES_LEFT, SERIES_RIGHT)
    x = left + (box["width"] - left - right) * 4.0 / 6.0  # t = 4 s of 0..6 s
    view.page.mouse.click(box["x"] + x, box["y"] + 40)
    view.settle()
    assert abs(view.frame()["t"] - 4.0) < 0.05


def test_follow_keeps_the_centroid_in_the_middle_and_the_zoom(pages, open_page):
    view = open_page(pages["no_arena"])
    scale = view.js("window.skyflock.camera(0, 'top').scale")
    view.page.check("#follow")
    view.set_range("#slider", 6.0)
    pos = view.positions(0, 6)
    w, h = view.size()
    np.testing.assert_allclose(view.screen(0, "top", pos.mean(axis=0)), [w / 2, h / 2], atol=1.0)
    assert view.js("window.skyflock.camera(0, 'top').scale") == scale


def test_the_paper_scale_fits_the_flock_and_the_target(pages, open_page):
    """A small flock and a target 1.8 km away in a 5 km arena: the view fits them, not the
    arena; the target's radius is drawn; "arena" zooms out to the whole arena."""
    view = open_page(pages["paper"])
    run = view.doc["runs"][0]
    w, h = view.size()
    target, radius = run["mission"]["target"], run["mission"]["radius"]
    centre = view.screen(0, "top", target)
    assert 0 < centre[0] < w and 0 < centre[1] < h
    corner = view.screen(0, "top", [2500.0, 2500.0])
    assert not (0 <= corner[0] < w and 0 <= corner[1] < h)  # the arena is larger than the view
    # the radius circle (red) on its east side
    edge = view.screen(0, "top", [target[0] + radius, target[1]])
    ring = [view.pixel(0, "top", [edge[0] + dx, edge[1]]) for dx in (-1, 0, 1)]
    assert any(p[0] > p[1] + 60 for p in ring), ring
    view.page.click("#fit-arena")
    view.settle()
    corner = view.screen(0, "top", [2500.0, 2500.0])
    assert 0 <= corner[0] < w and 0 <= corner[1] < h


def test_the_map_gets_the_space_at_1280_by_720(pages, open_page):
    view = open_page(pages["3d"], size=(1280, 720))
    h3d = view.js("document.getElementById('view-0-3d').getBoundingClientRect().height")
    assert h3d >= 480
    series = view.page.locator("#series").bounding_box()
    assert series["y"] + series["height"] <= 720  # the time labels are on screen
    assert view.js("document.documentElement.scrollHeight") <= 720
