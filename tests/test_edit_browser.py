"""acme-edit in a real browser: headless Chromium (Debian's ``chromium`` and
``chromium-driver``) driven by Selenium, on a server in a thread.

One pass through the editor as a user would go: a shipped 2D scene
(Figure 7's circles) is loaded, an object dragged, a velocity set by
dragging its arrow, an object dragged onto another (the start check fails
on the page) and the drag undone, a circle and a polygon added by clicking,
a bad value refused beside its field, ``frames`` set
in the form, the lattice shown, the scene saved and run, and the animation
seen; then a shipped 3D scene (the two small spheres) is opened, one sphere
deleted, the other dragged in the yz view and given a velocity in the xy
view, and saved as a new file.  The saved files are parsed and compared
with what the drags should have made, and screenshots are checked for each
object's colour where it was drawn.

With ``ACME_EDITOR_SCREENSHOT=PATH`` the 2D screenshot is also written to
PATH (docs/editor.png is made that way).
"""

import io
import os
import shutil
import threading
import time

import numpy as np
import pytest

from acme_classic.edit.api import Editor
from acme_classic.edit.server import EditorServer
from acme_classic.scene import parse_scene

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
TOL = 0.15          # scene units: a drag snaps to 0.1 and a pointer lands to a pixel

pytestmark = pytest.mark.skipif(
    not (os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER)),
    reason="needs Debian's chromium and chromium-driver (/usr/bin/chromium, /usr/bin/chromedriver): "
           "apt-get install -y chromium chromium-driver")
webdriver = pytest.importorskip("selenium.webdriver", reason="needs selenium (pip install -e '.[test]')")
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.actions.action_builder import ActionBuilder  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.common.keys import Keys  # noqa: E402
from selenium.webdriver.support.ui import Select, WebDriverWait  # noqa: E402
from PIL import Image  # noqa: E402


@pytest.fixture
def editor(tmp_path):
    root = tmp_path / "start"
    root.mkdir()
    for name in ("figure7_circles.dat", "two_spheres_small.dat"):
        shutil.copy(os.path.join(REPO, "input", name), root / name)
    server = EditorServer(Editor(str(root), str(root / "figure7_circles.dat")))
    threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True).start()
    yield server, root
    server.editor.runner.stop()
    server.shutdown()
    server.server_close()


@pytest.fixture
def driver(tmp_path):
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--no-first-run", "--window-size=1400,1100", "--force-device-scale-factor=1",
                f"--user-data-dir={tmp_path / 'chromium-profile'}"):
        options.add_argument(arg)
    browser = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    yield browser
    browser.quit()


# -- talking to the page -------------------------------------------------------------

def settle(d, timeout=20):
    """Wait until the page has loaded a scene and has no request in flight."""
    WebDriverWait(d, timeout).until(lambda d: d.execute_script(
        "return !!(window.acmeEditor && acmeEditor.state.scene) && acmeEditor.idle()"))


def js(d, code, *args):
    return d.execute_script("return " + code, *args)


def where(d, view, point):
    """Viewport pixels of a scene point in a view."""
    rect = js(d, "document.getElementById(arguments[0]).getBoundingClientRect().toJSON()", f"view-{view}")
    at = js(d, "acmeEditor.toClient(arguments[0], arguments[1])", view, point)
    return rect["left"] + at["x"], rect["top"] + at["y"]


def pixels_per_unit(d, view="xy"):
    return js(d, "acmeEditor.state.views.find(v => v.name === arguments[0]).s", view)


def drag(d, start, end):
    """Press at ``start``, move in two steps to ``end``, release (viewport pixels)."""
    actions = ActionBuilder(d)
    pointer = actions.pointer_action
    pointer.move_to_location(round(start[0]), round(start[1]))
    pointer.pointer_down()
    pointer.move_to_location(round((start[0] + end[0]) / 2), round((start[1] + end[1]) / 2))
    pointer.move_to_location(round(end[0]), round(end[1]))
    pointer.pointer_up()
    actions.perform()
    settle(d)


def click_at(d, at):
    actions = ActionBuilder(d)
    actions.pointer_action.move_to_location(round(at[0]), round(at[1]))
    actions.pointer_action.click()
    actions.perform()


def handle(d, view, name):
    rect = js(d, "document.getElementById(arguments[0]).getBoundingClientRect().toJSON()", f"view-{view}")
    at = js(d, "acmeEditor.handle(arguments[0], arguments[1])", view, name)
    return rect["left"] + at["x"], rect["top"] + at["y"]


def set_field(d, element_id, value):
    field = d.find_element(By.ID, element_id)
    field.send_keys(Keys.CONTROL, "a")
    field.send_keys(value, Keys.TAB)
    settle(d)


def screenshot(d):
    return Image.open(io.BytesIO(d.get_screenshot_as_png())).convert("RGB")


def colour_near(image, at, colour, radius=6, tolerance=40):
    """Some pixel within ``radius`` of ``at`` is ``colour`` (each channel within ``tolerance``)."""
    x, y = int(round(at[0])), int(round(at[1]))
    box = np.asarray(image.crop((x - radius, y - radius, x + radius + 1, y + radius + 1))).astype(int)
    return bool((np.abs(box - np.array(colour)).max(axis=2) <= tolerance).any())


def the_scene(d):
    return {o["name"]: o for o in js(d, "acmeEditor.state.scene.objects")}


# -- the test ------------------------------------------------------------------------

def test_edit_a_2d_and_a_3d_scene_in_the_browser(editor, driver):
    server, root = editor
    d = driver
    d.get(server.url)
    settle(d)
    assert set(the_scene(d)) == {"left", "right"}
    s = pixels_per_unit(d)
    arrow = js(d, "acmeEditor.scales().arrow")

    # Drag 'left' from its centre (13, 20) by (2, 3); set 'right''s velocity to (-3, 1.5) by its arrow.
    start = where(d, "xy", [13, 17])
    drag(d, start, (start[0] + 2 * s, start[1] - 3 * s))
    assert the_scene(d)["left"]["shapes"][0]["center"] == pytest.approx([15, 23], abs=TOL)
    drag(d, handle(d, "xy", "right"), where(d, "xy", [27 - 3 * arrow, 20 + 1.5 * arrow]))
    assert the_scene(d)["right"]["velocity"] == pytest.approx([-3, 1.5], abs=TOL)

    # Onto 'right': the start check that fails, as acme-sim would say it; then Undo.
    start = where(d, "xy", [15, 20])
    drag(d, start, (start[0] + 8 * s, start[1]))
    assert js(d, "acmeEditor.state.problems[0].kind") == "overlap"
    first = d.find_element(By.CSS_SELECTOR, "#problems li.first").text
    assert first.startswith("acme-sim would stop here: figure7_circles.dat:") and "overlap at the start" in first
    d.find_element(By.ID, "undo").click()
    settle(d)
    assert the_scene(d)["left"]["shapes"][0]["center"] == pytest.approx([15, 23], abs=TOL)
    assert js(d, "acmeEditor.state.problems.length") == 0

    # Add a circle at (30, 8) and a triangle clicked at (4, 4), (12, 4), (8, 10).
    d.find_element(By.CSS_SELECTOR, "[data-tool=circle]").click()
    click_at(d, where(d, "xy", [30, 8]))
    settle(d)
    d.find_element(By.CSS_SELECTOR, "[data-tool=polygon]").click()
    for vertex in ([4, 4], [12, 4], [8, 10]):
        click_at(d, where(d, "xy", vertex))
    d.find_element(By.ID, "finish-polygon").click()
    settle(d)
    assert set(the_scene(d)) == {"left", "right", "circle1", "polygon1"}

    # A bad value: the parser's message beside the field, the scene unchanged.
    assert js(d, "acmeEditor.state.selected") == "polygon1"      # a new object is selected, its form shown
    set_field(d, "object-form-restitution", "1.7")
    error = d.find_element(By.ID, "object-form-restitution-error").text
    assert error.endswith("restitution must be in (0, 1], got 1.7") and "figure7_circles.dat:" in error
    set_field(d, "scene-form-frames", "4")

    # The lattice, the start checks, save, run.
    d.find_element(By.ID, "lattice").click()
    WebDriverWait(d, 20).until(lambda d: js(d, "acmeEditor.state.lattices.size") == 4 and js(d, "acmeEditor.idle()"))
    left = js(d, "[...acmeEditor.state.lattices.values()].find(L => L.name === 'left')")
    assert left["particles"] == 448 and left["peripheral_count"] == 64
    assert "448 particles (64 peripheral" in d.find_element(By.ID, "legend").text
    assert "start checks pass" in d.find_element(By.ID, "problems").text
    d.find_element(By.ID, "save").click()
    WebDriverWait(d, 10).until(lambda d: d.find_element(By.ID, "status").text == "saved figure7_circles.dat")
    d.find_element(By.ID, "run-button").click()
    WebDriverWait(d, 60).until(lambda d: js(d, "acmeEditor.state.run && acmeEditor.state.run.state") in ("done", "failed"))
    assert js(d, "acmeEditor.state.run.state") == "done", d.find_element(By.ID, "run-status").text
    WebDriverWait(d, 10).until(lambda d: js(d, "document.getElementById('animation').complete && "
                                               "document.getElementById('animation').naturalWidth") > 0)
    assert d.find_element(By.ID, "animation").is_displayed()
    assert d.find_element(By.ID, "run-summary").text.startswith("4 frames,")
    assert js(d, "document.getElementById('run-progress').value") == 4

    # What was saved is what was done.
    saved = parse_scene(str(root / "figure7_circles.dat"))
    objs = {o.name: o for o in saved.objects}
    assert saved.frames == 4 and list(objs) == ["left", "right", "circle1", "polygon1"]
    assert objs["left"].shapes[0].center == pytest.approx((15, 23), abs=TOL)
    assert objs["left"].velocity == (2, 0)
    assert objs["right"].velocity == pytest.approx((-3, 1.5), abs=TOL)
    assert objs["circle1"].shapes[0].center == pytest.approx((30, 8), abs=TOL)
    assert np.allclose(objs["polygon1"].shapes[0].vertices, [[4, 4], [12, 4], [8, 10]], atol=TOL)
    assert (root / "figure7_circles.dat").read_text().startswith("# The thesis's Figure 7")
    assert (root / "frames" / "edit" / "figure7_circles" / "animation.gif").exists()

    image = screenshot(d)
    if os.environ.get("ACME_EDITOR_SCREENSHOT"):
        image.save(os.environ["ACME_EDITOR_SCREENSHOT"])
    for name, point in (("left", (15, 20.5)), ("right", (27, 17.5)), ("circle1", (30, 5.5)), ("polygon1", (8, 6))):
        assert colour_near(image, where(d, "xy", point), objs[name].color), name

    # The 3D scene: open it, delete ball_b, drag ball_a in yz by (3, -2), velocity (2, 1, 0) in xy.
    Select(d.find_element(By.ID, "file-list")).select_by_value("two_spheres_small.dat")
    WebDriverWait(d, 20).until(lambda d: js(d, "acmeEditor.state.file") == "two_spheres_small.dat")
    settle(d)
    assert js(d, "acmeEditor.state.views.map(v => v.name)") == ["xy", "xz", "yz"]
    click_at(d, where(d, "xz", [29, 20, 16]))
    WebDriverWait(d, 5).until(lambda d: js(d, "acmeEditor.state.selected") == "ball_b")
    d.find_element(By.ID, "delete").click()
    settle(d)
    assert set(the_scene(d)) == {"ball_a"}
    s = pixels_per_unit(d, "yz")
    start = where(d, "yz", [11, 20, 16])
    drag(d, start, (start[0] + 3 * s, start[1] + 2 * s))
    arrow = js(d, "acmeEditor.scales().arrow")
    drag(d, handle(d, "xy", "ball_a"), where(d, "xy", [11 + 2 * arrow, 23 + 1 * arrow, 18]))
    d.find_element(By.ID, "save").click()                  # not the scene given: save as a new file
    name = d.find_element(By.ID, "save-as-name")
    name.clear()
    name.send_keys("spheres_edited.dat")
    d.find_element(By.ID, "save-as-ok").click()
    WebDriverWait(d, 10).until(lambda d: d.find_element(By.ID, "status").text == "saved spheres_edited.dat")
    saved = parse_scene(str(root / "spheres_edited.dat"))
    assert [o.name for o in saved.objects] == ["ball_a"]
    ball = saved.objects[0]
    assert ball.shapes[0].center == pytest.approx((11, 23, 18), abs=TOL)
    assert ball.velocity == pytest.approx((2, 1, 0), abs=TOL)
    assert (root / "two_spheres_small.dat").read_text() == open(os.path.join(REPO, "input", "two_spheres_small.dat")).read()
    image = screenshot(d)
    for view, point in (("xy", (11, 20, 18)), ("xz", (11, 23, 14)), ("yz", (20, 18, 18))):
        assert colour_near(image, where(d, view, point), ball.color), view


def test_the_page_draws_at_once_says_what_it_waits_for_and_asks_before_leaving(tmp_path, driver, monkeypatch):
    """A scene whose cells auto takes long to resolve (here made 2.5 s slow) is drawn
    before it is resolved; the spinner names what the page waits for; a reload
    with an edit not saved asks first."""
    from acme_classic import resolution
    real = resolution.resolve

    def slow(scene, cutter="exact", data=None):
        time.sleep(2.5)
        return real(scene, cutter, data)
    monkeypatch.setattr(resolution, "resolve", slow)
    root = tmp_path / "start"
    root.mkdir()
    shutil.copy(os.path.join(REPO, "input", "auto_cells.dat"), root / "auto_cells.dat")
    server = EditorServer(Editor(str(root), str(root / "auto_cells.dat")))
    threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True).start()
    d = driver
    try:
        d.get(server.url)
        WebDriverWait(d, 1.5).until(lambda d: js(d, "!!(window.acmeEditor && acmeEditor.state.scene)"))
        assert set(the_scene(d)) == {"ball", "plank"}
        assert d.find_element(By.ID, "file-name").text == "auto_cells.dat"
        busy = d.find_element(By.ID, "busy")
        WebDriverWait(d, 1).until(lambda d: busy.is_displayed())
        assert busy.text == "start checks (resolving cells auto)…"
        assert d.find_element(By.ID, "problems").text == "checking…"
        settle(d)
        assert not busy.is_displayed() and "start checks pass" in d.find_element(By.ID, "problems").text
        # A reload asks first when an edit is not saved: the page cancels beforeunload (the browser's
        # own dialog, which headless Chromium answers by itself), and only then.
        assert reload_asks(d) is False
        set_field(d, "scene-form-frames", "5")
        assert reload_asks(d) is True
    finally:
        server.shutdown()
        server.server_close()


def reload_asks(d):
    """Reload the page; whether its beforeunload was cancelled (a listener added
    after the page's own notes it in sessionStorage, which outlives the reload)."""
    d.execute_script("sessionStorage.removeItem('asked'); window.addEventListener('beforeunload', (e) => "
                     "sessionStorage.setItem('asked', String(e.defaultPrevented && !!e.returnValue)));"
                     "setTimeout(() => location.reload(), 0);")
    WebDriverWait(d, 10).until(lambda d: js(d, "sessionStorage.getItem('asked')") is not None)
    settle(d)
    return js(d, "sessionStorage.getItem('asked')") == "true"
