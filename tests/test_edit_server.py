"""acme-edit's server without a browser (``acme_classic.edit``): the server
runs in a thread on a free port and is spoken to with urllib, as the page
would speak to it, and as a hostile page would try to.

The security checks (token, Host, Origin, paths), that a bad edit comes back
as the parser's message, that an unchanged scene saved again is the same
scene with its comments (every shipped scene), that two tabs cannot lose a
save silently, that the start checks say what ``model.build_world`` says,
that the lattice is ``creation.make_grid``'s, and a run to its animation.
"""

import glob
import json
import os
import shutil
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest

from acme_classic import creation, model
from acme_classic.classes import PERIPHERAL, UNDEFINED
from acme_classic.edit.api import Editor
from acme_classic.edit.server import EditorServer
from acme_classic.errors import SceneError
from acme_classic.scene import parse_scene_text

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
INPUT = os.path.join(REPO, "input")
SHIPPED = sorted(glob.glob(os.path.join(INPUT, "*.dat")))


class Client:
    """HTTP to one server: JSON in and out, the token sent unless told not to."""

    def __init__(self, server):
        self.server = server
        self.base = f"http://127.0.0.1:{server.port}"

    def call(self, method, path, body=None, token=True, headers=None, raw=None, content_type="application/json",
             timeout=30):
        data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
        req = urllib.request.Request(self.base + path, data=data, method=method)
        if data is not None:
            req.add_header("Content-Type", content_type)
        if token:
            req.add_header("X-ACME-Token", self.server.token)
        for key, value in (headers or {}).items():
            req.add_header(key, value)
        try:
            with urllib.request.urlopen(req, timeout=timeout) as res:
                status, payload, ctype = res.status, res.read(), res.headers.get("Content-Type", "")
        except urllib.error.HTTPError as err:
            status, payload, ctype = err.code, err.read(), err.headers.get("Content-Type", "")
        return status, (json.loads(payload) if ctype.startswith("application/json") else payload)

    def get(self, path, **kw):
        return self.call("GET", path, **kw)

    def post(self, path, body, **kw):
        return self.call("POST", path, body, **kw)


def start(root, scene):
    server = EditorServer(Editor(root, scene))
    threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True).start()
    return server


@pytest.fixture
def folder(tmp_path):
    """A start folder holding copies of the shipped scenes, and a folder beside it."""
    root = tmp_path / "start"
    shutil.copytree(INPUT, root / "input")
    shutil.copy(os.path.join(INPUT, "figure7_circles.dat"), root / "figure7_circles.dat")
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "secret.dat").write_text("extents 0 0 1 1\n")
    return root


@pytest.fixture
def client(folder):
    server = start(str(folder), str(folder / "figure7_circles.dat"))
    yield Client(server)
    server.editor.runner.stop()
    server.shutdown()
    server.server_close()


def edit(client, text, **body):
    return client.post("/api/edit", dict(body, text=text, file="figure7_circles.dat"))


# -- security ------------------------------------------------------------------------

def test_the_page_and_its_files_need_the_token(client):
    token = client.server.token
    status, page = client.get(f"/?token={token}", token=False)
    assert status == 200
    assert f'src="app.js?token={token}"'.encode() in page and f'href="style.css?token={token}"'.encode() in page
    for path in ("/", "/app.js", "/style.css", "/api/scene", "/api/run/animation.gif"):
        status, body = client.get(path, token=False)
        assert status == 403, path
        assert "token" in body["error"]
    for path in (f"/?token=wrong{token}", f"/app.js?token={token[:-1]}", "/style.css?token="):
        assert client.get(path, token=False)[0] == 403, path
    assert client.get(f"/app.js?token={token}", token=False)[0] == 200
    req = urllib.request.Request(f"{client.base}/?token={token}")
    with urllib.request.urlopen(req) as res:
        assert "Set-Cookie" not in res.headers and "Access-Control-Allow-Origin" not in res.headers
        assert "connect-src 'self'" in res.headers["Content-Security-Policy"]
        assert res.headers["Referrer-Policy"] == "no-referrer"


def test_api_refuses_a_missing_or_wrong_token(client):
    text = open(os.path.join(INPUT, "figure7_circles.dat")).read()
    status, body = client.post("/api/edit", {"text": text, "op": "delete", "name": "left"}, token=False)
    assert status == 403 and "token" in body["error"]
    status, _ = client.post("/api/save", {"file": "figure7_circles.dat", "text": "", "base": None},
                            token=False, headers={"X-ACME-Token": "x" * 32})
    assert status == 403


def test_another_host_is_refused(client):
    port = client.server.port
    for host in (f"evil.example:{port}", f"127.0.0.1:{port + 1}", "127.0.0.1", f"attacker.127.0.0.1.nip.io:{port}"):
        status, body = client.get("/api/scene", headers={"Host": host})
        assert status == 403 and "Host" in body["error"], host
    status, _ = client.get("/api/scene", headers={"Host": f"localhost:{port}"})
    assert status == 200


def test_another_origin_is_refused(client):
    text = open(os.path.join(INPUT, "figure7_circles.dat")).read()
    body = {"text": text, "op": "delete", "name": "left"}
    for origin in ("http://evil.example", f"http://127.0.0.1:{client.server.port + 1}", "null"):
        status, answer = client.post("/api/edit", body, headers={"Origin": origin})
        assert status == 403 and "origin" in answer["error"], origin
    for site in ("cross-site", "same-site"):             # same-site: a page on another port of 127.0.0.1
        status, _ = client.post("/api/edit", body, headers={"Sec-Fetch-Site": site})
        assert status == 403
    status, _ = client.get("/api/scene", headers={"Sec-Fetch-Site": "same-site"})
    assert status == 403
    status, _ = client.post("/api/edit", body, headers={"Origin": f"http://127.0.0.1:{client.server.port}"})
    assert status == 200
    # A form post (text/plain) is not JSON: refused before anything is done.
    status, _ = client.post("/api/edit", None, raw=json.dumps(body).encode(), content_type="text/plain")
    assert status == 415


def test_paths_outside_the_start_folder_are_refused(client, folder):
    outside = folder.parent / "outside"
    os.symlink(outside / "secret.dat", folder / "link.dat")
    for name in ("../outside/secret.dat", "input/../../outside/secret.dat", str(outside / "secret.dat"),
                 "/etc/passwd", "link.dat", "input/figure7_circles.py", "~/x.dat"):
        status, body = client.get("/api/scene?file=" + urllib.request.quote(name))
        assert status == 403, (name, body)
        assert "refused" in body["error"]
    status, _ = client.get("/api/scene?file=input/polygons.dat")
    assert status == 200
    for path in ("/../acme_classic/edit/server.py", "/static/../server.py", "//etc/passwd", "/api/../api/scene"):
        status, _ = client.get(path)
        assert status in (403, 404), path
    text = open(os.path.join(INPUT, "figure7_circles.dat")).read()
    for name in ("../evil.dat", str(folder.parent / "evil.dat"), "input/evil.dat", "..dat", "evil.txt", ".."):
        status, body = client.post("/api/save", {"name": name, "text": text})
        assert status == 403, name
    # a file that is neither the scene given nor one this server created is read-only
    status, page = client.get("/api/scene?file=input/polygons.dat")
    status, body = client.post("/api/save", {"file": "input/polygons.dat", "text": page["text"], "base": page["version"]})
    assert status == 403 and "read-only" in body["error"]
    assert sorted(os.listdir(folder.parent)) == ["outside", "start"]
    assert sorted(os.listdir(outside)) == ["secret.dat"]


# -- edits ---------------------------------------------------------------------------

def test_a_bad_edit_returns_the_parsers_message(client):
    status, page = client.get("/api/scene")
    text = page["text"]
    status, body = edit(client, text, op="set", name="left", key="restitution", value="1.7")
    assert status == 422
    assert body["error"] == "figure7_circles.dat:17: restitution must be in (0, 1], got 1.7"
    assert body["field"] == "restitution" and body["line"] == 17
    status, body = edit(client, text, op="set", name="left", key="radius", value="-2")
    assert status == 422 and body["error"].endswith("radius must be > 0, got -2") and body["field"] == "radius"
    status, body = edit(client, text, op="set", key="extents", value="0 0 40")
    assert status == 422 and "extents needs 4 or 6 numbers" in body["error"] and body["field"] == "extents"
    status, body = edit(client, text, op="paste", block="object left\n  type circle\nend\n")
    assert status == 422 and "already used" in body["error"]
    status, body = edit(client, text, op="rename", name="left", new="no/slash")
    assert status == 422 and body["field"] == "name"
    assert body["error"] == "figure7_circles.dat:11: object name 'no/slash' may hold only letters, digits, _ - ."
    status, body = edit(client, text, op="rename", name="left", new="right")
    assert status == 422 and body["error"] == "figure7_circles.dat:25: object name 'right' is already used at line 11"
    for bad in ({"op": "explode"}, {"op": "move", "name": "left", "delta": [1]},
                {"op": "set", "name": "left", "key": "mass", "value": "1\nobject x"},
                {"op": "velocity", "name": "nobody", "value": [1, 2]}):
        status, body = edit(client, text, **bad)
        assert status in (400, 404) and body["error"], bad
    status, _ = client.post("/api/edit", None, raw=b"{not json")
    assert status == 400
    status, again = client.get("/api/scene")          # still serving, the file untouched
    assert status == 200 and again["text"] == text and again["version"] == page["version"]


def test_edits_change_only_their_lines(client):
    _, page = client.get("/api/scene")
    text = page["text"]
    _, body = edit(client, text, op="move", name="left", delta=[1.5, -2])
    assert "center 14.5 18" in body["text"] and "center 27 20" in body["text"]
    assert body["text"].replace("center 14.5 18", "center 13 20") == text
    _, body = edit(client, text, op="velocity", name="right", value=[-3, 1.25])
    assert "velocity -3 1.25" in body["text"]
    scene = parse_scene_text(body["text"])
    assert scene.objects[1].velocity == (-3.0, 1.25)
    _, body = edit(client, text, op="duplicate", name="left")
    copy = parse_scene_text(body["text"]).objects[2]
    assert body["selected"] == copy.name == "left1" and copy.color == (230, 60, 40)
    _, checks = client.post("/api/check", {"text": body["text"], "file": "figure7_circles.dat"})
    assert checks["problems"] == []
    _, body = edit(client, text, op="delete", name="left")
    assert [o.name for o in parse_scene_text(body["text"]).objects] == ["right"]


def test_every_object_type_can_be_added(folder):
    for scene_file, kinds in (("figure7_circles.dat", ("circle", "polygon", "curve")),
                              ("input/two_spheres_small.dat", ("sphere", "mesh", "surface"))):
        server = start(str(folder), str(folder / scene_file))
        try:
            client = Client(server)
            _, page = client.get("/api/scene")
            dim = page["scene"]["dim"]
            for kind in kinds:
                body = {"op": "add", "kind": kind, "text": page["text"], "file": scene_file}
                if kind == "polygon":
                    body["vertices"] = [[2, 2], [8, 2], [5, 7]]
                else:
                    body["at"] = [32.0] * dim
                status, answer = client.post("/api/edit", body)
                assert status == 200, answer
                added = parse_scene_text(answer["text"]).objects[-1]
                assert added.name == answer["selected"] == f"{kind}1"
                assert added.type == {"circle": 0, "sphere": 1, "polygon": 2, "mesh": 3, "curve": 4, "surface": 5}[kind]
                drawn = answer["scene"]["objects"][-1]
                assert drawn["shapes"] and drawn["type_name"] == kind
                if kind != "polygon":
                    assert np.allclose(drawn["anchor"], 32.0, atol=0.6), (kind, drawn["anchor"])
                status, pasted = client.post("/api/template", {"text": page["text"], "kind": kind})
                assert status == 200 and pasted["block"].startswith(f"object {kind}1\n")
        finally:
            server.shutdown()
            server.server_close()


def test_move_translates_every_shape_and_keeps_comments(client):
    text = open(os.path.join(INPUT, "egg_shell.dat")).read()
    text = text.replace("  cells 16\n", "  cells 16   # a comment the user wrote\n")
    body = {"text": text, "file": "input/egg_shell.dat", "op": "move", "name": "egg", "delta": [1, 2.5, -3]}
    status, answer = client.post("/api/edit", body)
    assert status == 200
    before, after = parse_scene_text(text), parse_scene_text(answer["text"])
    for old, new in zip(before.objects[1].shapes, after.objects[1].shapes):
        p0, p1 = np.asarray(old.points), np.asarray(new.points)
        assert np.allclose(p1 - p0, [1, 2.5, -3], atol=1e-9)
        assert np.array_equal(old.weights, new.weights)
    assert before.objects[0] == after.objects[0]
    assert "  cells 16   # a comment the user wrote\n" in answer["text"]
    assert answer["text"].splitlines()[:8] == text.splitlines()[:8]


@pytest.mark.parametrize("path", SHIPPED, ids=[os.path.basename(p) for p in SHIPPED])
def test_an_unchanged_scene_saved_again_is_the_same_scene(tmp_path, path):
    """Load, save as it is: the same bytes, the same parsed scene.  Then every
    object moved and moved back, saved: the same scene, every comment kept."""
    name = os.path.basename(path)
    shutil.copy(path, tmp_path / name)
    server = start(str(tmp_path), str(tmp_path / name))
    try:
        client = Client(server)
        _, page = client.get("/api/scene")
        original = open(path, encoding="utf-8").read()
        assert page["text"] == original and page["writable"]
        status, saved = client.post("/api/save", {"file": name, "text": page["text"], "base": page["version"]})
        assert status == 200 and saved["version"] == page["version"]
        assert (tmp_path / name).read_text(encoding="utf-8") == original
        text = page["text"]
        dim = page["scene"]["dim"]
        for obj in page["scene"]["objects"]:
            for delta in ([0.75] * dim, [-0.75] * dim):
                _, answer = client.post("/api/edit", {"text": text, "file": name, "op": "move", "name": obj["name"],
                                                      "delta": delta})
                text = answer["text"]
        status, _ = client.post("/api/save", {"file": name, "text": text, "base": saved["version"]})
        assert status == 200
        written = (tmp_path / name).read_text(encoding="utf-8")
        assert same_scene(parse_scene_text(written, name), parse_scene_text(original, name))
        comments = [line.partition("#")[2] for line in original.splitlines() if "#" in line]
        assert [line.partition("#")[2] for line in written.splitlines() if "#" in line] == comments
    finally:
        server.shutdown()
        server.server_close()


def same_scene(a, b):
    """Parsed scenes equal, numbers to 1e-9 (a moved-back coordinate may be written 20 for 20.000000)."""
    def numbers(scene):
        out = []
        for obj in scene.objects:
            for shape in obj.shapes:
                for key, entries in sorted(shape.data.items()):
                    for args, _ in entries:
                        out.append([float(x) if key != "face" and key != "edge" else int(x) for x in args])
        return out
    fields = lambda s: [{k: v for k, v in vars(o).items() if k not in ("shapes", "lines")} for o in s.objects]
    globals_ = lambda s: {k: v for k, v in vars(s).items() if k not in ("objects", "lines", "path", "text")}
    na, nb = numbers(a), numbers(b)
    return (fields(a) == fields(b) and globals_(a) == globals_(b) and len(na) == len(nb)
            and all(np.allclose(x, y, atol=1e-9) for x, y in zip(na, nb)))


def test_comments_go_with_their_object(client):
    text = ("# my scene\nextents 0 0 40 40   # the box\n\n"
            "object a   # the first\n  type circle\n  # about a\n  color 1 2 3\n  mass 1\n  youngs 300\n"
            "  restitution 0.8\n  cells 8\n  center 10 10\n  radius 3   # small\nend\n\n"
            "object b\n  type circle\n  # about b\n  mass 1\n  youngs 300\n  restitution 0.8\n  cells 8\n"
            "  center 30 30\n  radius 3\nend\n")
    _, answer = edit(client, text, op="delete", name="b")
    _, answer = edit(client, answer["text"], op="set", name="a", key="mass", value="2")
    _, answer = edit(client, answer["text"], op="move", name="a", delta=[1, 1])
    out = answer["text"]
    for kept in ("# my scene", "extents 0 0 40 40   # the box", "object a   # the first", "  # about a",
                 "  radius 3   # small", "  center 11 11", "  mass 2"):
        assert kept in out.splitlines(), kept
    assert "about b" not in out


# -- saving --------------------------------------------------------------------------

def test_two_tabs_cannot_lose_a_save_silently(client, folder):
    _, tab_a = client.get("/api/scene")
    _, tab_b = client.get("/api/scene")
    _, edit_a = edit(client, tab_a["text"], op="set", name="left", key="mass", value="2")
    _, edit_b = edit(client, tab_b["text"], op="set", name="right", key="mass", value="3")
    status, saved_a = client.post("/api/save", {"file": "figure7_circles.dat", "text": edit_a["text"],
                                                "base": tab_a["version"]})
    assert status == 200
    status, refused = client.post("/api/save", {"file": "figure7_circles.dat", "text": edit_b["text"],
                                                "base": tab_b["version"]})
    assert status == 409
    assert "changed since this page loaded it" in refused["error"] and refused["version"] == saved_a["version"]
    assert (folder / "figure7_circles.dat").read_text() == edit_a["text"]
    status, saved_b = client.post("/api/save", {"name": "mine.dat", "text": edit_b["text"]})
    assert status == 200 and saved_b["file"] == "mine.dat" and saved_b["writable"]
    assert (folder / "mine.dat").read_text() == edit_b["text"]
    status, again = client.post("/api/save", {"name": "mine.dat", "text": edit_b["text"]})
    assert status == 409 and "exists already" in again["error"]
    status, _ = client.post("/api/save", {"file": "mine.dat", "text": edit_a["text"], "base": saved_b["version"]})
    assert status == 200                                   # a file this server created is writable
    (folder / "figure7_circles.dat").write_text(edit_b["text"])     # another program saves
    status, _ = client.post("/api/save", {"file": "figure7_circles.dat", "text": edit_a["text"],
                                          "base": saved_a["version"]})
    assert status == 409


def test_a_save_that_does_not_parse_is_refused(client, folder):
    _, page = client.get("/api/scene")
    status, body = client.post("/api/save", {"file": "figure7_circles.dat", "text": "extents 0 0 1\n",
                                             "base": page["version"]})
    assert status == 422 and "figure7_circles.dat:1:" in body["error"]
    assert (folder / "figure7_circles.dat").read_text() == page["text"]


def test_a_new_scene_file_is_created_on_the_first_save(folder):
    server = start(str(folder), str(folder / "fresh.dat"))
    try:
        client = Client(server)
        _, page = client.get("/api/scene")
        assert page["file"] == "fresh.dat" and page["version"] is None and page["writable"]
        assert page["scene"]["objects"]
        status, saved = client.post("/api/save", {"file": "fresh.dat", "text": page["text"], "base": None})
        assert status == 200 and (folder / "fresh.dat").read_text() == page["text"]
    finally:
        server.shutdown()
        server.server_close()


# -- checks and lattices -------------------------------------------------------------

FAILING = {
    "outside": ("center 13 20", "center 3 20"),
    "overlap": ("center 27 20", "center 22 20"),
    "contact": ("center 27 20", "center 24.9 20"),
}


@pytest.mark.parametrize("kind", sorted(FAILING))
def test_start_checks_say_what_build_world_says(client, kind):
    text = open(os.path.join(INPUT, "figure7_circles.dat")).read().replace(*FAILING[kind])
    status, body = client.post("/api/check", {"text": text, "file": "figure7_circles.dat"})
    assert status == 200
    problems = body["problems"]
    scene = parse_scene_text(text, "figure7_circles.dat")
    with pytest.raises(SceneError) as exc:
        model.build_world(scene, scene.methods())
    assert problems[0]["kind"] == kind and problems[0]["message"] == str(exc.value)
    if kind in ("overlap", "contact"):
        lo, hi = np.array([7, 14]), np.array([33, 26])
        assert problems[0]["points"] and all(np.all((lo <= p) & (p <= hi)) for p in problems[0]["points"])
    else:
        assert problems[0]["box"] == [[-3.0, 14.0], [9.0, 26.0]]


def test_start_checks_pass_on_the_shipped_scenes(client):
    for name in ("figure7_circles.dat", "polygons.dat", "nurbs_blob.dat", "two_spheres_small.dat", "mesh_die.dat"):
        text = open(os.path.join(INPUT, name)).read()
        status, body = client.post("/api/check", {"text": text, "file": name})
        assert status == 200 and body["problems"] == [], name


@pytest.mark.parametrize("name,obj", [("figure7_circles.dat", "left"), ("polygons.dat", "block"),
                                      ("nurbs_blob.dat", "blob"), ("mesh_die.dat", "die")])
def test_the_lattice_is_the_cutters(client, name, obj):
    text = open(os.path.join(INPUT, name)).read()
    status, lattice = client.post("/api/lattice", {"text": text, "name": obj})
    assert status == 200
    spec = next(o for o in parse_scene_text(text).objects if o.name == obj)
    grid = creation.make_grid(spec, "exact")
    idx, pos = grid.nodes(grid.cell != UNDEFINED)
    assert lattice["particles"] == len(pos) and lattice["spacing"] == grid.spacing
    assert np.allclose(np.reshape(lattice["points"], pos.shape), pos, atol=1e-6)
    assert lattice["peripheral"] == (grid.cell[idx] == PERIPHERAL).astype(int).tolist()
    assert 0 < lattice["peripheral_count"] < lattice["particles"]
    thesis = client.post("/api/lattice", {"text": "cutter thesis\n" + text, "name": obj})[1]
    assert thesis["cutter"] == "thesis" and thesis["particles"] == int((creation.make_grid(spec, "thesis").cell != 0).sum())


# -- runs and the command ------------------------------------------------------------

def wait_run(client, states=("done", "failed", "stopped"), timeout=60):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        _, info = client.get("/api/run")
        if info["state"] in states:
            return info
        time.sleep(0.1)
    raise AssertionError(f"the run did not finish: {info}")


def test_a_run_gives_frames_and_an_animation(client, folder):
    text = open(os.path.join(INPUT, "figure7_circles.dat")).read().replace("frames 31", "frames 4")
    status, info = client.post("/api/run", {"text": text, "file": "figure7_circles.dat"})
    assert status == 200 and info["state"] == "running" and info["total"] == 4
    status, busy = client.post("/api/run", {"text": text, "file": "figure7_circles.dat"})
    assert status == 409 or busy["state"] != "running"
    info = wait_run(client)
    assert info["state"] == "done", info
    assert info["summary"].startswith("4 frames,") and info["done"] == 4
    run_dir = folder / "frames" / "edit" / "figure7_circles"
    assert info["folder"] == os.path.join("frames", "edit", "figure7_circles")
    assert sorted(p.name for p in run_dir.glob("frame*.txt")) == [f"frame000{i}.txt" for i in range(4)]
    status, gif = client.get(info["animation"])
    assert status == 200 and gif[:6] == b"GIF89a"


def test_a_run_can_be_stopped_and_a_bad_one_says_why(client):
    text = open(os.path.join(INPUT, "figure7_circles.dat")).read().replace("frames 31", "frames 100000")
    status, info = client.post("/api/run", {"text": text, "file": "figure7_circles.dat"})
    assert status == 200
    time.sleep(0.5)
    status, info = client.post("/api/run/stop", {})
    info = wait_run(client)
    assert info["state"] == "stopped"
    status, _ = client.get("/api/run/animation.gif")
    assert status == 404
    bad = open(os.path.join(INPUT, "figure7_circles.dat")).read().replace("center 27 20", "center 22 20")
    client.post("/api/run", {"text": bad, "file": "figure7_circles.dat"})
    info = wait_run(client)
    assert info["state"] == "failed" and "overlap at the start" in info["message"]


def test_acme_edit_prints_its_url_and_stops_on_sigterm(folder):
    cmd = [sys.executable, "-c", "import sys; from acme_classic.edit import main; sys.exit(main())",
           "figure7_circles.dat"]
    proc = subprocess.Popen(cmd, cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("acme-edit: figure7_circles.dat at http://127.0.0.1:")
        url = line.split(" at ")[1].split()[0]
        assert "?token=" in url and len(url.split("?token=")[1]) >= 32
        with urllib.request.urlopen(url, timeout=10) as res:
            assert res.status == 200 and b"acme-edit" in res.read()
    finally:
        proc.terminate()
        out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0 and out == "" and err == ""
    status = subprocess.run(cmd[:3] + ["--port", "70000"], cwd=folder, capture_output=True, text=True)
    assert status.returncode == 2 and status.stderr.startswith("acme-edit: ")


def test_a_run_replaces_only_its_own_folder(client, folder):
    """A run's name is a plain file stem: "..", "." or a name with a separator
    would put acme-sim's ``--force`` on the start folder's own frames/ (or on
    frames/edit/ itself); and a frames/edit/NAME that is a symbolic link is not the run's own."""
    own = folder / "frames" / "frame0000.txt"
    own.parent.mkdir()
    own.write_text("the user's own frame\n")
    (folder / "frames" / "edit").mkdir()
    (folder / "frames" / "edit" / "keep.txt").write_text("x\n")
    text = open(os.path.join(INPUT, "figure7_circles.dat")).read().replace("frames 31", "frames 2")
    for name in ("..", ".", "../..", "input/..", "...", "x\\..", "\0", ".dat/.."):
        status, body = client.post("/api/run", {"text": text, "file": name})
        assert status in (400, 403), (name, status, body)
        assert "name" in body["error"], body
    time.sleep(0.3)
    assert own.read_text() == "the user's own frame\n"
    assert sorted(os.listdir(folder / "frames" / "edit")) == ["keep.txt"]
    os.symlink(folder / "frames", folder / "frames" / "edit" / "figure7_circles")
    status, body = client.post("/api/run", {"text": text, "file": "figure7_circles.dat"})
    assert status == 403 and "link" in body["error"], body
    time.sleep(0.3)
    assert own.read_text() == "the user's own frame\n"
    assert client.get("/api/run")[1]["state"] == "idle"


# -- the HTTP layer under abuse --------------------------------------------------------

def raw_request(server, data, timeout=5, linger=False):
    """Send ``data`` on a fresh socket; the status line and headers of the answer
    (b'' when the server closed without one).  ``linger``: reset the connection
    (RST) right after sending instead of reading."""
    import socket
    import struct
    sock = socket.create_connection(("127.0.0.1", server.port), timeout=timeout)
    try:
        sock.sendall(data)
        if linger:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            return b""
        answer = b""
        while b"\r\n\r\n" not in answer:
            chunk = sock.recv(65536)
            if not chunk:
                break
            answer += chunk
        return answer
    finally:
        sock.close()


def head_of(server, method="POST", path="/api/check", extra=b""):
    host = f"127.0.0.1:{server.port}".encode()
    return (method.encode() + b" " + path.encode() + b" HTTP/1.1\r\nHost: " + host + b"\r\nX-ACME-Token: "
            + server.token.encode() + b"\r\nContent-Type: application/json\r\n" + extra)


def test_a_body_length_that_is_negative_missing_or_garbled_is_refused(client):
    server = client.server
    for length, status in ((b"-1", b"400"), (b"-99999999", b"400"), (b"12abc", b"400"), (b"1e3", b"400"),
                           (b"5000001", b"413")):
        # the body is not ended: a server that reads to the end of it (length -1) hangs here
        answer = raw_request(server, head_of(server, extra=b"Content-Length: " + length + b"\r\n\r\n{\"text\": "))
        assert answer.split(b" ")[1] == status, (length, answer[:200])
    answer = raw_request(server, head_of(server, extra=b"\r\n"))
    assert answer.split(b" ")[1] == b"411", answer[:200]
    assert client.get("/api/files")[0] == 200


def test_every_answer_carries_the_security_headers(client):
    """http.server's own error pages too: a bad request line (400), a header too long
    (431), a method it does not know (501), an HTTP version it does not speak (505)."""
    from acme_classic.edit.server import HEADERS
    server = client.server
    host = f"Host: 127.0.0.1:{server.port}\r\n".encode()
    cases = {b"400": b"GARBAGE\r\n\r\n",
             b"431": b"GET / HTTP/1.1\r\n" + host + b"X-Long: " + b"a" * 70000 + b"\r\n\r\n",
             b"501": b"BREW / HTTP/1.1\r\n" + host + b"\r\n", b"505": b"GET / HTTP/2.0\r\n" + host + b"\r\n",
             b"403": b"GET /api/scene HTTP/1.1\r\n" + host + b"\r\n"}
    for status, request in cases.items():
        answer = raw_request(server, request).decode("latin-1")
        assert answer.split(" ")[1] == status.decode(), (status, answer[:300])
        for key, value in HEADERS.items():
            assert f"\r\n{key}: {value}\r\n" in answer, (status, key)


def test_an_internal_error_does_not_tell_the_page_where_files_are(tmp_path, capsys):
    """A 500 says what failed, not the absolute path of the start folder; the console has the rest."""
    (tmp_path / "sub").mkdir()
    server = start(str(tmp_path), str(tmp_path / "sub" / "scene.dat"))
    try:
        client = Client(server)
        _, page = client.get("/api/scene")
        shutil.rmtree(tmp_path / "sub")                  # the scene's folder goes away under the editor
        status, body = client.post("/api/save", {"file": page["file"], "text": page["text"], "base": None})
        assert status >= 500 and "scene.dat" in body["error"], body
        assert str(tmp_path) not in json.dumps(body), body
        server.editor.files = lambda query: (_ for _ in ()).throw(RuntimeError(f"broken at {tmp_path}/x"))
        status, body = client.get("/api/files")
        assert status == 500 and "RuntimeError" in body["error"] and str(tmp_path) not in json.dumps(body), body
    finally:
        server.shutdown()
        server.server_close()
    assert f"broken at {tmp_path}/x" in capsys.readouterr().err          # the console is the user's own


def test_a_client_that_hangs_up_leaves_no_traceback(client, capsys):
    server = client.server
    host = f"Host: 127.0.0.1:{server.port}\r\n".encode()
    for request in (b"GET /api/scene HTTP/1.1\r\n" + host,                  # reset while the request is read
                    b"GET /api/scene HTTP/1.1\r\n" + host + b"\r\n",        # reset before the 403 is written
                    head_of(server, "POST", "/api/files", b"Content-Length: 100000\r\n\r\n{")):   # mid-body
        for _ in range(3):
            raw_request(server, request, linger=True)
    time.sleep(0.3)
    assert client.get("/api/files")[0] == 200
    err = capsys.readouterr().err
    assert "Traceback" not in err and "Error" not in err, err


def test_a_save_does_not_follow_a_link_planted_at_a_temporary_name(client, folder):
    outside = folder.parent / "outside"
    for name in (".figure7_circles.dat.acme-edit.tmp", ".figure7_circles.dat.tmp"):
        os.symlink(outside / "planted.dat", folder / name)
    os.symlink(outside / "secret.dat", folder / ".figure7_circles.dat.acme-edit.tmp2")
    _, page = client.get("/api/scene")
    _, changed = edit(client, page["text"], op="set", name="left", key="mass", value="2")
    status, _ = client.post("/api/save", {"file": "figure7_circles.dat", "text": changed["text"],
                                          "base": page["version"]})
    assert status == 200
    assert (folder / "figure7_circles.dat").read_text() == changed["text"]
    assert not os.path.islink(folder / "figure7_circles.dat")
    assert sorted(os.listdir(outside)) == ["secret.dat"] and (outside / "secret.dat").read_text() == "extents 0 0 1 1\n"
    assert not [n for n in os.listdir(folder) if n.startswith(".") and not os.path.islink(folder / n)]


def test_a_new_object_in_a_cells_auto_scene_gets_cells_auto(client):
    text = open(os.path.join(INPUT, "auto_cells.dat")).read()
    status, answer = client.post("/api/edit", {"text": text, "file": "input/auto_cells.dat", "op": "add",
                                               "kind": "circle", "at": [50, 30]})
    assert status == 200, answer
    added = parse_scene_text(answer["text"]).objects[-1]
    assert added.name == "circle1" and added.auto and added.cells is None
    _, pasted = client.post("/api/template", {"text": text, "kind": "polygon"})
    assert "\n  cells auto\n" in pasted["block"]
    _, plain = client.post("/api/template", {"text": open(os.path.join(INPUT, "figure7_circles.dat")).read(),
                                             "kind": "polygon"})
    assert "\n  cells 16\n" in plain["block"]


# -- time limits and work done once ----------------------------------------------------

AUTO = open(os.path.join(INPUT, "auto_cells.dat")).read()


@pytest.fixture
def spinning(monkeypatch):
    """``resolution.resolve`` replaced by a loop that never ends by itself (as the
    consistency refinement did on a beam 2,000 long beside a ball of radius 1):
    yields the record of the loops started and ended."""
    from acme_classic import resolution
    record, real = {"started": 0, "ended": 0, "stop": threading.Event()}, resolution.resolve

    def resolve(scene, cutter="exact", data=None):
        record["started"] += 1
        try:
            while not record["stop"].is_set():
                sum(range(100))
        finally:
            record["ended"] += 1
        return real(scene, cutter, data)          # let go by the test: the real one
    monkeypatch.setattr(resolution, "resolve", resolve)
    yield record
    record["stop"].set()                    # a server that cannot stop it: the test's loops end anyway


def test_a_request_that_runs_too_long_is_stopped_and_says_so(client, spinning):
    client.server.editor.time_limit = 1.0
    began = time.monotonic()
    status, body = client.post("/api/check", {"text": AUTO, "file": "input/auto_cells.dat"}, timeout=8)
    took = time.monotonic() - began
    assert status == 503 and "longer than 1 s" in body["error"] and "start checks" in body["error"], body
    assert 1.0 <= took < 3.0
    end = time.monotonic() + 3
    while spinning["ended"] < spinning["started"] and time.monotonic() < end:
        time.sleep(0.05)
    assert spinning["started"] == spinning["ended"] == 1            # the loop was stopped, not left spinning
    status, body = client.post("/api/lattice", {"text": AUTO, "name": "ball"}, timeout=8)
    assert status == 503 and "lattice" in body["error"]
    began = time.monotonic()
    status, page = client.get("/api/scene?file=input/auto_cells.dat")       # drawing needs no resolution
    assert status == 200 and [o["name"] for o in page["scene"]["objects"]] == ["ball", "plank"]
    assert time.monotonic() - began < 1.0


def test_a_newer_check_from_the_page_supersedes_the_running_one(client, spinning):
    results = {}

    def ask(label, text):
        results[label] = client.post("/api/check", {"text": text, "file": "input/auto_cells.dat", "page": "p1"},
                                     timeout=10)
    first = threading.Thread(target=ask, args=("first", AUTO))
    first.start()
    time.sleep(0.3)
    began = time.monotonic()
    moved = AUTO.replace("center 30 26", "center 30 27")
    second = threading.Thread(target=ask, args=("second", moved))
    second.start()
    first.join(timeout=5)
    assert not first.is_alive() and time.monotonic() - began < 2.0
    status, body = results["first"]
    assert status == 409 and body["superseded"], body
    spinning["stop"].set()
    second.join(timeout=5)
    assert results["second"][0] == 200


def test_the_resolution_is_made_once_for_a_text_and_kept_across_edits_that_leave_it(client, monkeypatch):
    from acme_classic import resolution
    real, calls = resolution.resolve, []

    def counted(scene, cutter="exact", data=None):
        calls.append(scene.objects[0].shapes[0].center)
        time.sleep(0.3)                     # long enough for the requests below to meet
        return real(scene, cutter, data)
    monkeypatch.setattr(resolution, "resolve", counted)
    file = "input/auto_cells.dat"
    status, page = client.get("/api/scene?file=" + file)
    assert status == 200 and calls == []                   # the drawing needs no resolution
    answers = []
    asks = [("/api/check", {"text": AUTO, "file": file})] * 2 + [
        ("/api/lattice", {"text": AUTO, "file": file, "name": name}) for name in ("ball", "plank")]
    threads = [threading.Thread(target=lambda a: answers.append(client.post(*a)), args=(a,)) for a in asks]
    for t in threads:
        t.start()
    time.sleep(0.1)
    began = time.monotonic()
    assert client.get("/api/files")[0] == 200 and time.monotonic() - began < 0.25     # not behind them
    for t in threads:
        t.join(timeout=20)
    assert [a[0] for a in answers] == [200] * 4 and len(calls) == 1
    cells = {c.name: c.cells for c in real(parse_scene_text(AUTO, file), "exact")}
    assert {a[1]["name"]: a[1]["cells"] for a in answers if "particles" in a[1]} == cells
    # a colour, a comment, the frame count: the same resolution
    _, recoloured = edit(client, AUTO, op="set", name="ball", key="color", value="10 20 30")
    _, refr = edit(client, recoloured["text"] + "# a comment\n", op="set", key="frames", value="5")
    assert client.post("/api/check", {"text": refr["text"], "file": file})[0] == 200 and len(calls) == 1
    # a move can change it (the fall height under gravity, the spacing next to another): resolved again
    _, moved = edit(client, AUTO, op="move", name="ball", delta=[0, 3])
    _, checked = client.post("/api/check", {"text": moved["text"], "file": file})
    assert len(calls) == 2 and checked["problems"] == []


def test_a_resolution_that_fails_is_the_first_start_problem(client, monkeypatch):
    from acme_classic import resolution

    def conflict(scene, cutter="exact", data=None):
        raise SceneError(scene.path, scene.objects[1].line, "cells auto: 'plank' and 'ball' cannot meet")
    monkeypatch.setattr(resolution, "resolve", conflict)
    status, body = client.post("/api/check", {"text": AUTO, "file": "input/auto_cells.dat"})
    assert status == 200, body
    first = body["problems"][0]
    assert first["kind"] == "resolution" and first["line"] == 23
    assert first["message"] == "input/auto_cells.dat:23: cells auto: 'plank' and 'ball' cannot meet"
    status, body = client.post("/api/lattice", {"text": AUTO, "file": "input/auto_cells.dat", "name": "ball"})
    assert status == 422 and body["error"] == first["message"]
