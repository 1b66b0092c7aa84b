"""The web app's endpoints, through Starlette's test client, against the pipeline.debug API called directly."""

import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from serve_pixels import overlapped_pixel
from starlette.testclient import TestClient

from pipeline.data import scene_path
from pipeline.debug import steps
from pipeline.debug.frame_views import frame_view
from pipeline.debug.session import summary
from pipeline.debug.shader_steps import ShaderSession
from pipeline.images.files import read_image
from pipeline.serve import spaces, tables
from pipeline.serve.app import create_app
from pipeline.serve.plain import plain
from pipeline.serve.server import Served, ServeError

TOKEN = "a-test-token"
CUBE = 1


@pytest.fixture
def client(frame):
    """A new app per test (it is cheap: the frame is the package's), so that each test is seen to build the
    endpoints it calls (tools/mutate runs a mutant of create_app's handlers against the tests that call it)."""
    return TestClient(create_app(frame, TOKEN), headers={"X-Pipeline-Token": TOKEN})


def get(client, path, **params):
    response = client.get(path, params=params)
    assert response.status_code == 200, response.text
    return response.json()


def png_pixels(content, tmp_path):
    path = tmp_path / "got.png"
    path.write_bytes(content)
    return read_image(path)


def test_a_request_without_the_token_or_with_another_is_refused(frame, client):
    bare = TestClient(create_app(frame, TOKEN))
    for path in ("/", "/api/scene", "/static/app.js", "/api/pixel?x=1&y=1"):
        assert bare.get(path).status_code == 403
        assert bare.get(path, params={"token": "wrong"}).status_code == 403
    assert bare.get("/api/scene", params={"token": TOKEN}).status_code == 200
    page = bare.get("/", params={"token": TOKEN}).text
    assert f"static/app.js?token={TOKEN}" in page and "{{token}}" not in page     # the page's own files carry it


def test_paths_out_of_the_static_folder_are_not_found(client):
    assert client.get("/static/app.js").status_code == 200
    for path in ("/static/%2e%2e/app.py", "/static/..%2fapp.py", "/static/%2e%2e/%2e%2e/cli.py", "/static//etc/passwd"):
        assert client.get(path).status_code == 404, path


def test_the_scene_lists_the_objects_and_each_draws_stages(frame, client):
    scene = get(client, "/api/scene")
    assert (scene["width"], scene["height"]) == (frame.framebuffer.width, frame.framebuffer.height)
    assert [o["name"] for o in scene["objects"]] == [o.name for o in frame.objects]
    assert [o["stages"] for o in scene["objects"]] == [steps.Stepper(o.trace).stages for o in frame.objects]
    assert scene["objects"][CUBE]["counts"] == frame.objects[CUBE].trace.counts


def test_every_stage_record_is_a_page_of_the_records_own_arrays(frame, client):
    stepper = steps.Stepper(frame.objects[CUBE].trace)
    for stage in stepper.stages:
        stepper.goto(stage)
        record = stepper.record[0] if isinstance(stepper.record, list) else stepper.record
        page = get(client, f"/api/objects/{CUBE}/stages/{stage}", offset=3, limit=4)
        assert page["summary"] == summary(record)
        names = [c["name"] for c in page["columns"]]
        assert names, stage
        for j, name in enumerate(names):
            value = record
            for part in name.split("."):
                value = value[part] if isinstance(value, dict) else (value if part == "value" else getattr(value, part))
            assert [row[j] for row in page["data"]] == plain(value[3:7]), (stage, name)
    clip = get(client, f"/api/objects/{CUBE}/stages/clip", limit=2)
    assert clip["rows"] == len(frame.objects[CUBE].trace.clipped.pos_clip) and len(clip["data"]) == 2


def test_a_page_is_never_more_than_the_most_rows_and_chunks_are_checked(frame, client):
    floor = frame.objects[0].trace
    page = get(client, "/api/objects/0/stages/interpolate", limit=10**9)
    assert page["rows"] == len(floor.fragments[0].x) > tables.MOST_ROWS
    assert len(page["data"]) == tables.MOST_ROWS
    wrong = client.get("/api/objects/0/stages/interpolate", params={"chunk": page["chunks"]})
    assert wrong.status_code == 400 and "chunk" in wrong.json()["error"]


def test_the_framebuffer_before_and_after_a_draw_are_the_traces_own(frame, client, tmp_path):
    cube, ball = frame.objects[CUBE].trace, frame.objects[CUBE + 1].trace
    colour = client.get(f"/api/objects/{CUBE}/framebuffer.png", params={"stage": "clip", "buffer": "color"})
    assert np.array_equal(png_pixels(colour.content, tmp_path), cube.before[0][::-1])
    rasterised = png_pixels(client.get(f"/api/objects/{CUBE}/framebuffer.png", params={"stage": "rasterise"}).content,
                            tmp_path)[::-1]
    covered = np.zeros(cube.before[1].shape, bool)
    for c in cube.coverage:
        covered[c.y, c.x] = True
    assert covered.any() and np.array_equal(rasterised[~covered], cube.before[0][~covered])
    assert np.array_equal(rasterised[covered][:, :3], cube.before[0][covered][:, :3] // 2 + np.array([127, 0, 127]))
    last = steps.Stepper(cube).stages[-1]
    after = client.get(f"/api/objects/{CUBE}/framebuffer.png", params={"stage": last})
    assert np.array_equal(png_pixels(after.content, tmp_path), ball.before[0][::-1])
    info = get(client, f"/api/objects/{CUBE}/framebuffer", stage=last)
    drawn = ball.before[1][ball.before[1] < 1]
    assert info["written"] and info["depth_range"] == [float(drawn.min()), float(drawn.max())]
    depth = png_pixels(client.get(f"/api/objects/{CUBE}/framebuffer.png", params={"stage": last, "buffer": "depth"})
                       .content, tmp_path)
    assert (depth[::-1][ball.before[1] == 1][:, 0] == 255).all() and (depth[::-1][ball.before[1] < 1][:, 0] < 235).all()
    x, y = overlapped_pixel(frame)
    value = get(client, f"/api/objects/{CUBE}/value", stage=last, x=x, y=y)
    assert value["color"] == ball.before[0][y, x].tolist() and value["depth"] == float(ball.before[1][y, x])


def test_a_pixels_history_is_the_debuggers(frame, client):
    x, y = overlapped_pixel(frame)
    got = get(client, "/api/pixel", x=x, y=y)
    expected = [(i, steps.pixel(o.trace, x, y)) for i, o in enumerate(frame.objects)]
    expected = [(i, h) for i, h in expected if h.fragments]
    assert len(got["objects"]) == len(expected) >= 2
    for entry, (i, history) in zip(got["objects"], expected):
        assert entry["object"] == i and entry["text"] == str(history)
        assert entry["fragments"] == plain(history.fragments) and entry["final"] == history.final.tolist()
    assert got["color"] == frame.framebuffer.color[y, x].tolist()
    assert client.get("/api/pixel", params={"x": 10**6, "y": 0}).json()["error"].startswith("pixel (1000000, 0)")


def test_a_vertex_and_a_primitive_journey_are_the_debuggers(frame, client):
    trace = frame.objects[CUBE].trace
    vertex = get(client, f"/api/objects/{CUBE}/vertices/5")
    report = steps.vertex(trace, 5)
    assert vertex["text"] == str(report) and vertex["spaces"] == [[s, plain(p)] for s, p in report.spaces]
    primitive = get(client, f"/api/objects/{CUBE}/primitives/3")
    assert primitive["text"] == str(steps.primitive(trace, 3))
    assert "not in this draw" in client.get(f"/api/objects/{CUBE}/vertices/9999").json()["error"]


def test_the_spaces_are_the_records_positions_and_the_vertex_reports(frame, client):
    trace = frame.objects[CUBE].trace
    got = get(client, f"/api/objects/{CUBE}/spaces")
    shown = {space: np.array(p, np.float64) for space, p in got["positions"].items()}
    assert np.array_equal(shown["world"], np.round(trace.geometry.pos_world[:, :3].astype(np.float64), 5))
    assert np.allclose(shown["clip"], trace.shaded.pos_clip[:, :3], rtol=0, atol=5e-6)
    report = dict(steps.vertex(trace, 5).spaces)
    row = got["vertex_id"].index(5)
    for space, name in (("model", "model space"), ("view", "view space (eye)"), ("ndc", "NDC"),
                        ("window", "window (pixels, depth)")):
        assert np.allclose(shown[space][row], report[name][:3], rtol=0, atol=5e-6), space
    camera = get(client, "/api/camera")
    view = np.c_[np.array(camera["frustum"]["world"]), np.ones(8)] @ trace.geometry.view.astype(np.float64).T
    assert np.allclose(view[:, :3], camera["frustum"]["view"], atol=1e-4)


def test_a_big_mesh_sends_some_of_its_primitives_with_the_vertices_they_use(frame, client, monkeypatch):
    monkeypatch.setattr(spaces, "MOST_PRIMITIVES", 100)
    ball = frame.objects[2].trace
    got = get(client, "/api/objects/2/spaces")
    assert len(got["faces"]) == 100 and got["left_out"] == len(ball.primitives.vertices) - 100
    ids = np.array(got["vertex_id"])[np.array(got["faces"])]
    rows = ball.primitives.vertices[np.isin(ball.primitives.primitive_id, got["primitive_id"])]
    assert np.array_equal(ids, ball.vertices.vertex_id[rows])


def test_stepping_a_fragment_shader_follows_the_shader_session(frame, client):
    x, y = overlapped_pixel(frame)
    last = next(o for o in reversed(frame.objects) if steps.pixel(o.trace, x, y).fragments)
    session = ShaderSession(steps.shader_trace(last.call, last.trace, pixel=(x, y)), last.call.program.fragment)
    state = client.post("/api/shader/start", params={"x": x, "y": y}).json()
    assert state["target"] == f"pixel ({x}, {y}) of {last.name}" and state["length"] == len(session.trace)
    assert state["source"] == last.call.program.fragment.source.text.splitlines()
    for _ in range(3):
        state = client.post("/api/shader/move/step").json()
        assert state["line"] == session.step().line
    assert state["variables"] == plain(session.current.variables)
    state = client.post("/api/shader/watches", params={"expression": "n.z"}).json()
    session.watch("n.z")
    assert state["watches"] == plain(session.values())
    later = session.trace[-1].line
    state = client.put(f"/api/shader/breakpoints/{later}", params={"condition": "n.z > -2.0"}).json()
    session.break_at(later, "n.z > -2.0")
    assert state["breakpoints"] == {str(later): "n.z > -2.0"}
    state = client.post("/api/shader/move/continue").json()
    assert state["line"] == session.continue_().line and state["at_breakpoint"] == session.at_breakpoint
    assert client.post("/api/shader/move/back").json()["position"] == state["position"] - 1
    bad = client.post("/api/shader/watches", params={"expression": "__import__('os')"})
    assert bad.status_code == 400 and bad.json()["error"]
    assert client.post("/api/shader/move/jump").status_code == 400


def test_stepping_a_vertex_shader(frame, client):
    o = frame.objects[CUBE]
    session = ShaderSession(steps.shader_trace(o.call, o.trace, vertex=2), o.call.program.vertex)
    state = client.post("/api/shader/start", params={"object": CUBE, "vertex": 2}).json()
    assert state["target"] == "vertex 2 of cube" and state["stage"] == "vertex"
    assert client.post("/api/shader/move/next").json()["line"] == session.next().line


def test_a_frame_view_is_the_debuggers(frame, client, tmp_path):
    o = frame.objects[CUBE]
    line = next(i + 1 for i, text in enumerate(o.call.program.fragment.source.text.splitlines()) if "vec3 n =" in text)
    got = get(client, f"/api/objects/{CUBE}/view", expression="n.z", line=line)
    view = frame_view(o.call, o.trace, "n.z", line)
    assert got["count"] == view.count and got["legend"] == list(view.legend)
    import base64

    assert np.array_equal(png_pixels(base64.b64decode(got["image"].split(",", 1)[1]), tmp_path), view.image())
    assert "line" in client.get(f"/api/objects/{CUBE}/view", params={"expression": "n.z", "line": 9999}).json()["error"]


def test_the_stage_diff_is_the_prompts_with_the_stages_rows_marked(frame, client):
    from pipeline.scene.diff import diff_scene

    got = get(client, f"/api/objects/{CUBE}/diff", stage="ndc")
    (name, report), = diff_scene(frame.scene, frame.time, only=CUBE)
    assert got["title"] == f"object {CUBE} ({name}), stage ndc:"
    assert [row["text"] for row in got["rows"]] == str(report).splitlines()
    assert [row["text"].split()[0] for row in got["rows"] if row["marked"]] == ["NDC"]


def test_a_shader_past_its_time_answers_with_its_error(frame, client, monkeypatch):
    from pipeline.glsl.executor.watchdog import ShaderTimeout

    def too_slow(*args, **kwargs):
        raise ShaderTimeout("lit.frag", 30, 0, "30 s", pixel=(4, 5))

    monkeypatch.setattr(steps, "shader_trace", too_slow)
    answer = client.post("/api/shader/start", params={"x": 4, "y": 5})
    assert answer.status_code == 400 and answer.json()["error"].startswith("lit.frag:30: this loop was still running")


def test_mistakes_answer_400_with_the_librarys_message(client):
    assert "no stage 'clipping'" in client.get(f"/api/objects/{CUBE}/stages/clipping").json()["error"]
    assert client.get("/api/pixel", params={"x": "ten", "y": 1}).json() == {"error": "x must be a whole number, got 'ten'"}
    assert "object 99 does not exist" in client.get("/api/objects/99/spaces").json()["error"]


def test_the_server_listens_on_localhost_and_wants_its_token(frame):
    served = Served(frame).start()
    try:
        assert served.host == "127.0.0.1" and served.url.startswith(f"http://127.0.0.1:{served.port}/?token=")
        with urllib.request.urlopen(served.url, timeout=10) as page:
            assert page.status == 200
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(f"http://127.0.0.1:{served.port}/api/scene", timeout=10)
        assert refused.value.code == 403
        with pytest.raises(ServeError, match=f"cannot listen on 127.0.0.1:{served.port}"):
            Served(frame, port=served.port)
    finally:
        served.stop()


def test_pipeline_serve_prints_its_address_and_serves_it(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "pipeline", "serve", "--size", "32x24", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines = [proc.stdout.readline() for _ in range(2)]
        assert lines[0].startswith("pipeline serve: the frame debugger of ") and "default.toml" in lines[0]
        address = lines[1].strip()
        assert address.startswith("http://127.0.0.1:") and "/?token=" in address
        with urllib.request.urlopen(address.replace("/?", "/api/scene?"), timeout=20) as answer:
            assert b'"width":32' in answer.read()
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def test_a_pixel_on_the_frames_edges_answers_and_one_past_them_is_refused(frame, client):
    """The served frame is 96 x 72: its last column and row answer with the framebuffer's values there (the
    history's fields named as the page reads them), one past either edge is a 400 that says the size."""
    width, height = frame.framebuffer.width, frame.framebuffer.height
    assert (width, height) == (96, 72)
    for x, y in ((width - 1, height - 1), (0, height - 1), (width - 1, 0), overlapped_pixel(frame)):
        got = get(client, "/api/pixel", x=x, y=y)
        assert (got["x"], got["y"]) == (x, y) and got["color"] == frame.framebuffer.color[y, x].tolist()
        drawn = [(i, o.name) for i, o in enumerate(frame.objects) if steps.pixel(o.trace, x, y).fragments]
        assert [(h["object"], h["name"]) for h in got["objects"]] == drawn
        assert len(drawn) >= 2 or x in (0, width - 1)
        value = get(client, f"/api/objects/{CUBE}/value", x=x, y=y, stage="fetch")
        assert value["color"] == frame.objects[CUBE].trace.before[0][y, x].tolist()
    for x, y in ((width, 0), (0, height), (-1, 0), (0, -1)):
        for path in ("/api/pixel", f"/api/objects/{CUBE}/value"):
            answer = client.get(path, params={"x": x, "y": y, "stage": "fetch"})
            assert answer.status_code == 400
            assert answer.json()["error"] == f"pixel ({x}, {y}) is outside the 96 x 72 framebuffer", path


def test_the_framebuffer_is_marked_covered_exactly_where_its_picture_has_the_overlay(frame, client, tmp_path):
    """'covered' says the colour picture carries the draw's coverage: at the per-fragment stages before the
    write the picture differs from the framebuffer the draw found, at the geometry stages it is that one."""
    before = frame.objects[CUBE].trace.before[0][::-1]
    for stage in steps.Stepper(frame.objects[CUBE].trace).stages[:-1]:
        info = get(client, f"/api/objects/{CUBE}/framebuffer", stage=stage)
        answer = client.get(f"/api/objects/{CUBE}/framebuffer.png", params={"stage": stage})
        assert answer.headers["content-type"] == "image/png"
        # the picture changes with the stage under one address: a browser must not show a cached one
        assert "no-store" in answer.headers["cache-control"].lower()
        marked = not np.array_equal(png_pixels(answer.content, tmp_path), before)
        assert info["covered"] is marked and info["written"] is False, stage
        assert (info["width"], info["height"]) == (96, 72) and info["object"] == CUBE
    assert get(client, f"/api/objects/{CUBE}/framebuffer", stage="rasterise")["covered"]


def test_a_stage_page_names_its_object_its_stage_and_the_stages_with_the_current_bracketed(frame, client):
    names = get(client, "/api/scene")["objects"][CUBE]["stages"]
    for k, stage in enumerate(names):
        page = get(client, f"/api/objects/{CUBE}/stages/{stage}", limit=1)
        assert (page["object"], page["stage"]) == (CUBE, stage)
        assert page["stages"] == " -> ".join(f"[{s}]" if j == k else s for j, s in enumerate(names))


def test_the_scene_names_its_file_time_and_each_objects_shaders(frame, client):
    scene = get(client, "/api/scene")
    assert scene["file"] == str(scene_path("default.toml")) and scene["time"] == 0.0
    assert [o["index"] for o in scene["objects"]] == list(range(len(frame.objects)))
    assert scene["objects"][CUBE]["mode"] == "triangles"
    assert [(o["vertex_shader"], o["fragment_shader"]) for o in scene["objects"]] == [
        (o.call.program.vertex.source.name, o.call.program.fragment.source.name) for o in frame.objects]
    assert Path(scene["objects"][CUBE]["fragment_shader"]).name == "lit.frag"


def test_a_breakpoint_set_and_cleared_and_a_session_at_the_start_of_object_0(frame, client):
    """DELETE clears the line's breakpoint (continue then runs to the end); a vertex session without object=
    is over object 0's vertex shader, as the prompt's 'glsl vertex' is."""
    assert client.get("/api/shader").json() == {"error": "no GLSL session: start one for a vertex or a pixel"}
    state = client.post("/api/shader/start", params={"vertex": 2}).json()
    assert state["target"] == f"vertex 2 of {frame.objects[0].name}" and frame.objects[0].name == "floor"
    o = frame.objects[0]
    session = ShaderSession(steps.shader_trace(o.call, o.trace, vertex=2), o.call.program.vertex)
    assert state["length"] == len(session.trace)
    stop = session.trace[-1].line
    assert client.put(f"/api/shader/breakpoints/{stop}").json()["breakpoints"] == {str(stop): None}
    cleared = client.delete(f"/api/shader/breakpoints/{stop}")
    assert cleared.status_code == 200 and cleared.json()["breakpoints"] == {}
    state = client.post("/api/shader/move/continue").json()
    assert state["finished"] and not state["at_breakpoint"] and state["position"] == len(session.trace) - 1
    assert client.get("/api/shader").json() == state
    for route in ("/api/shader/watches", f"/api/objects/{CUBE}/view"):
        answer = client.post(route) if "watches" in route else client.get(route, params={"line": 3})
        assert answer.status_code == 400
        assert answer.json()["error"].endswith("needs expression=EXPR (GLSL names)") and "a " in answer.json()["error"]
    assert client.post("/api/shader/start").json()["error"].startswith("start a GLSL session with object=N&vertex=I")


def test_the_stack_is_the_functions_being_run(frame, client):
    """Inside blinn_phong (lit.frag's lines 19 to 24), called from main, the stack is main then blinn_phong."""
    x, y = overlapped_pixel(frame)
    client.post("/api/shader/start", params={"x": x, "y": y})
    stacks = {}
    for _ in range(40):
        state = client.post("/api/shader/move/step").json()
        stacks[state["line"]] = state["stack"]
        if state["finished"]:
            break
    inside = [line for line in stacks if 19 < line < 24]
    assert inside and all(stacks[line][-1] == "blinn_phong" and len(stacks[line]) == 2 for line in inside)
    assert all(len(stacks[line]) == 1 for line in stacks if line > 26)


def test_a_pixel_no_object_drew_has_no_fragment_shader_to_step(frame, client):
    covered = np.zeros(frame.framebuffer.depth.shape, bool)
    for o in frame.objects:
        for f in o.trace.fragments:
            covered[f.y, f.x] = True
    y, x = map(int, np.argwhere(~covered)[0])
    answer = client.post("/api/shader/start", params={"x": x, "y": y})
    assert answer.status_code == 400
    assert answer.json() == {"error": f"no object shaded a fragment at pixel ({x}, {y})"}


def test_the_heat_map_counts_the_fragments_that_ran_each_line(frame, client, tmp_path):
    """Each line of lit.frag's main and of blinn_phong (which main calls twice) was run by every fragment the
    cube shaded: the heat map sends that count per line, worked out here from the cube's shaded fragments."""
    import base64

    from pipeline.debug.frame_views import heat_map

    o = frame.objects[CUBE]
    shaded = sum(len(s.fragments.x) - (0 if s.fragments.helper is None else int(s.fragments.helper.sum()))
                 for s in o.trace.shaded_fragments)
    got = get(client, f"/api/objects/{CUBE}/heat")
    lines = {int(k): v for k, v in got["lines"].items()}
    source = o.call.program.fragment.source.text.splitlines()
    line = next(i + 1 for i, text in enumerate(source) if "vec3 n = normalize" in text)
    spec = next(i + 1 for i, text in enumerate(source) if "float diffuse =" in text)
    assert shaded > 0 and lines[line] == shaded and lines[spec] == shaded
    result = heat_map(o.call, o.trace)
    assert got["table"] == result.table()
    assert np.array_equal(png_pixels(base64.b64decode(got["image"].split(",", 1)[1]), tmp_path), result.image())


DIVIDES = """#version 330 core
out vec4 frag_color;
void main() {
    int k = int(gl_FragCoord.x) % 4;
    frag_color = vec4(float(8 / k) / 8.0, 0.0, 0.0, 1.0);
}
"""


def test_the_check_finds_the_division_by_zero_on_every_fourth_column(tmp_path):
    """A shader dividing by int(gl_FragCoord.x) % 4 divides by zero exactly on the fragments whose x is a
    multiple of 4: the check's answer names that line and rule, those fragments' count and some of them."""
    import pipeline as pl

    (tmp_path / "div.frag").write_text(DIVIDES)
    (tmp_path / "s.toml").write_text('[camera]\neye = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n'
                                     '[[objects]]\nname = "box"\nmesh = "cube"\nfragment_shader = "div.frag"\n')
    frame = pl.render(tmp_path / "s.toml", size=(24, 16), trace=True)
    client = TestClient(create_app(frame, TOKEN), headers={"X-Pipeline-Token": TOKEN})
    (finding,) = get(client, "/api/objects/0/check")["findings"]
    xs = np.concatenate([s.fragments.x if s.fragments.helper is None else s.fragments.x[~s.fragments.helper]
                         for s in frame.objects[0].trace.shaded_fragments])
    assert (finding["rule"], finding["line"]) == ("integer division by zero", 5)
    assert finding["count"] == int((xs % 4 == 0).sum()) > 0
    assert finding["examples"] and all(x % 4 == 0 for x, _ in finding["examples"])
    assert finding["text"].startswith(f"{tmp_path / 'div.frag'}:5: integer division by zero")
    assert "object 1 does not exist" in client.get("/api/objects/1/check").json()["error"]


def test_vertices_behind_the_eye_have_no_ndc_and_those_just_in_front_have_theirs(tmp_path):
    """The eye inside a unit cube (at z = 0.3): its front corners are behind the eye (w = -0.2: no NDC, no
    window position, sent as "NaN") and its back corners have 0 < w = 0.8 < 1: NDC is clip / w and the window
    position glViewport's and glDepthRange's, worked out here in float64."""
    import pipeline as pl

    scene = pl.load_scene(text='[camera]\neye = [0.0, 0.0, 0.3]\ntarget = [0.0, 0.0, 0.0]\n'
                               '[[objects]]\nname = "box"\nmesh = "cube"\n')
    frame = pl.render(scene, size=(32, 24), trace=True)
    trace = frame.objects[0].trace
    got = spaces.object_spaces(frame, 0)
    rows = np.unique(trace.primitives.vertices)
    assert got["vertex_id"] == trace.vertices.vertex_id[rows].tolist()
    clip = trace.shaded.pos_clip[rows].astype(np.float64)
    w = clip[:, 3]
    assert np.allclose(np.unique(w.round(6)), [-0.2, 0.8])
    ndc = clip[:, :3] / w[:, None]
    window = np.c_[(ndc[:, 0] + 1) * 32 / 2, (ndc[:, 1] + 1) * 24 / 2, (ndc[:, 2] + 1) / 2]
    for space, expected in (("ndc", ndc), ("window", window)):
        shown = got["positions"][space]
        for row, ahead in enumerate(w > 0):
            if ahead:
                assert np.allclose(shown[row], expected[row], rtol=1e-6, atol=1e-5), space
            else:
                assert shown[row] == ["NaN"] * 3, space
    assert got["mode"] == "triangles"


def test_a_big_mesh_is_sent_from_its_first_primitive_to_its_last(frame, monkeypatch):
    monkeypatch.setattr(spaces, "MOST_PRIMITIVES", 100)
    ball = frame.objects[2].trace
    ids = spaces.object_spaces(frame, 2)["primitive_id"]
    assert ids[0] == ball.primitives.primitive_id[0] and ids[-1] == ball.primitives.primitive_id[-1]
    gaps = np.diff(np.searchsorted(ball.primitives.primitive_id, ids))
    assert gaps.max() - gaps.min() <= 1                                 # evenly spread


def test_each_objects_mode_and_the_camera_frustum_cut_beyond_the_farthest_vertex(frame, client):
    """The frustum's far corners lie 1.2 times the farthest vertex's distance in front of the eye (view space
    z = -1.2 d), its near ones on the near plane (0.1); its 12 edges join corners one axis apart (corner k's
    bits are x, y, z); the viewport and depth range are the draw's (the whole 96 x 72 frame, 0 to 1)."""
    assert [get(client, f"/api/objects/{i}/spaces")["mode"] for i in range(len(frame.objects))] == [
        o.trace.primitives.mode for o in frame.objects]
    camera = get(client, "/api/camera")
    farthest = max(float(-o.trace.geometry.pos_view[:, 2].min()) for o in frame.objects)
    view = np.array(camera["frustum"]["view"])
    assert np.allclose(view[4:, 2], -1.2 * farthest) and np.allclose(view[:4, 2], -0.1)
    edges = camera["edges"]
    assert len(edges) == 12 and len({tuple(sorted(e)) for e in edges}) == 12
    assert all(bin(a ^ b).count("1") == 1 for a, b in edges)
    assert camera["viewport"] == [0, 0, 96, 72] and camera["depth_range"] == [0.0, 1.0]
    assert camera["spaces"] == ["model", "world", "view", "clip", "ndc", "window"]


def _flattened(record, prefix=""):
    """A record's fields by the names the page shows: nested records and dicts as 'a.b'."""
    import dataclasses

    if isinstance(record, np.ndarray):
        return {"value": record}
    out = {}
    for f in dataclasses.fields(record):
        value = getattr(record, f.name)
        if dataclasses.is_dataclass(value):
            out.update(_flattened(value, prefix + f.name + "."))
        elif isinstance(value, dict):
            out.update({f"{prefix}{f.name}.{k}": v for k, v in value.items()})
        else:
            out[prefix + f.name] = value
    return out


def test_every_field_of_a_record_is_a_column_of_its_rows_or_a_field_with_its_shape(frame, client):
    """The arrays with one entry per row are the columns (their per-row shape and type), every other field is
    listed once with its shape and type, and its value when it has at most 16 numbers; a cube has 24 vertices
    (4 a face) and 12 triangles."""
    stepper = steps.Stepper(frame.objects[CUBE].trace)
    for stage in stepper.stages:
        stepper.goto(stage)
        record = stepper.record[0] if isinstance(stepper.record, list) else stepper.record
        fields = _flattened(record)
        page = get(client, f"/api/objects/{CUBE}/stages/{stage}", offset=1, limit=2)
        columns = {c["name"]: c for c in page["columns"]}
        others = {f["name"]: f for f in page["fields"]}
        assert sorted([*columns, *others]) == sorted(fields) and len(columns) + len(others) == len(fields), stage
        assert page["offset"] == 1 and len(page["data"]) == 2
        for name, column in columns.items():
            value = fields[name]
            assert len(value) == page["rows"] and column["shape"] == list(value.shape[1:])
            assert column["dtype"] == str(value.dtype)
        for name, field in others.items():
            value = fields[name]
            if isinstance(value, np.ndarray):
                assert value.ndim == 0 or len(value) != page["rows"], (stage, name)
                assert (field["shape"], field["dtype"]) == (list(value.shape), str(value.dtype))
                assert field.get("value", "not sent") == (plain(value) if value.size <= 16 else "not sent")
            else:
                assert (field["shape"], field["dtype"], field["value"]) == (None, type(value).__name__, plain(value))
    assert get(client, f"/api/objects/{CUBE}/stages/fetch")["rows"] == 24
    assert get(client, f"/api/objects/{CUBE}/stages/assembly")["rows"] == 12


def test_a_page_of_another_chunk_and_the_offsets_and_limits_refused(monkeypatch):
    import pipeline as pl
    import pipeline.gl.draw

    monkeypatch.setattr(pipeline.gl.draw, "CHUNK_FRAGMENTS", 200)        # the floor's fragments in several chunks
    frame = pl.render(scene_path("default.toml"), size=(48, 36), trace=True)
    client = TestClient(create_app(frame, TOKEN), headers={"X-Pipeline-Token": TOKEN})
    floor = frame.objects[0].trace
    stepper = steps.Stepper(floor)
    stepper.goto("interpolate")
    assert len(stepper.record) > 1
    page = get(client, "/api/objects/0/stages/interpolate", chunk=1, limit=3)
    assert (page["chunk"], page["chunks"]) == (1, len(stepper.record))
    assert [row[0] for row in page["data"]] == stepper.record[1].x[:3].tolist() and page["columns"][0]["name"] == "x"
    assert page["rows"] == len(stepper.record[1].x) and page["summary"] == summary(stepper.record[1])
    assert get(client, "/api/objects/0/stages/clip")["chunk"] is None
    for offset, limit in ((-1, 5), (0, 0), (-1, 0)):
        answer = client.get("/api/objects/0/stages/clip", params={"offset": offset, "limit": limit})
        assert answer.status_code == 400 and answer.json()["error"] == (
            f"offset must be 0 or more and limit 1 or more, got offset {offset}, limit {limit}")


def test_a_draw_with_no_fragments_has_empty_fragment_stages(tmp_path):
    """A cube behind the eye: the clipper leaves nothing, so the per-fragment stages have no chunk and no row."""
    import pipeline as pl

    scene = pl.load_scene(text='[camera]\neye = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n[[objects]]\n'
                               'name = "behind"\nmesh = "cube"\ntransform = { translate = [0.0, 0.0, 10.0] }\n')
    frame = pl.render(scene, size=(16, 12), trace=True)
    client = TestClient(create_app(frame, TOKEN), headers={"X-Pipeline-Token": TOKEN})
    page = get(client, "/api/objects/0/stages/rasterise")
    assert {k: page[k] for k in ("chunks", "chunk", "rows", "offset", "columns", "data", "fields")} == {
        "chunks": 0, "chunk": 0, "rows": 0, "offset": 0, "columns": [], "data": [], "fields": []}
    assert page["summary"] == summary([])
    info = get(client, "/api/objects/0/framebuffer", stage="rasterise")
    assert info["written"] is False and info["depth_range"] is None


def test_plain_values_are_strict_json_with_javascripts_spellings():
    """What the page gets for NaN and the infinities is how JavaScript prints them (String(NaN) is 'NaN'),
    -0 is 0, dict keys are strings as JSON's are, and everything goes through json.dumps(allow_nan=False)."""
    import json
    import math
    from dataclasses import dataclass

    @dataclass
    class Record:
        values: np.ndarray
        named: dict
        pair: tuple

    for dtype in (np.float32, np.float64):
        got = plain(np.array([[1.5, -0.0], [np.nan, np.inf], [-np.inf, 2.0]], dtype))
        assert got == [[1.5, 0.0], ["NaN", "Infinity"], ["-Infinity", 2.0]]
        assert math.copysign(1.0, got[0][1]) == 1.0
        assert math.copysign(1.0, plain(np.array([-0.0], dtype))[0]) == 1.0
    assert [plain(v) for v in (math.nan, math.inf, -math.inf, np.float32("nan"), np.float64("-inf"))] == [
        "NaN", "Infinity", "-Infinity", "NaN", "-Infinity"]
    assert plain(np.array([1.0, math.nan, None, np.float32(2.5)], object)) == [1.0, "NaN", None, 2.5]
    record = Record(np.array([3, 4], np.int64), {27: np.float32(0.5), "x": (math.inf, 1)}, (np.int32(7), -math.inf))
    got = plain(record)
    assert got == {"values": [3, 4], "named": {"27": 0.5, "x": ["Infinity", 1]}, "pair": [7, "-Infinity"]}
    assert json.loads(json.dumps(got, allow_nan=False)) == got
    assert type(got["pair"][0]) is int and plain(np.bool_(True)) is True


def test_the_first_draw_finds_the_cleared_framebuffer_and_the_last_leaves_the_frames_picture(frame, client, tmp_path):
    """Before object 0 draws, the framebuffer is the clear: one colour, depth 1 everywhere (a white depth
    picture, no depth range); after the last object's last stage it is the frame's own image."""
    first = png_pixels(client.get("/api/objects/0/framebuffer.png", params={"stage": "fetch"}).content, tmp_path)
    assert len(np.unique(first.reshape(-1, first.shape[-1]), axis=0)) == 1
    depth = png_pixels(client.get("/api/objects/0/framebuffer.png", params={"stage": "fetch", "buffer": "depth"}).content,
                       tmp_path)
    assert (depth[..., :3] == 255).all()
    assert get(client, "/api/objects/0/framebuffer", stage="fetch")["depth_range"] is None
    last = len(frame.objects) - 1
    final = steps.Stepper(frame.objects[last].trace).stages[-1]
    picture = client.get(f"/api/objects/{last}/framebuffer.png", params={"stage": final})
    assert np.array_equal(png_pixels(picture.content, tmp_path), frame.image())
    assert get(client, f"/api/objects/{last}/framebuffer", stage=final)["written"] is True
    wrong = client.get("/api/objects/0/framebuffer.png", params={"stage": "clip", "buffer": "stencil"})
    assert wrong.status_code == 400 and wrong.json() == {"error": "buffer must be one of color, depth, got 'stencil'"}


def test_servers_take_free_ports_side_by_side_on_ipv4_and_ipv6_each_with_its_own_token_and_quietly(frame, capfd):
    """Two servers with the default port listen at once (each a free port), one on IPv6's ::1 with its address
    in brackets; each token is 24 random bytes (as Jupyter's), URL-safe; uvicorn logs nothing below a warning,
    so `pipeline serve` prints only its address; the serving threads are named for a stack dump, and do not
    keep Python from exiting."""
    import base64
    import threading

    capfd.readouterr()
    servers = [Served(frame), Served(frame), Served(frame, host="::1")]
    try:
        for s in servers:
            s.start()
        assert len({s.port for s in servers}) == 3 and len({s.token for s in servers}) == 3
        for s in servers:
            assert len(base64.urlsafe_b64decode(s.token + "=" * (-len(s.token) % 4))) == 24
            with urllib.request.urlopen(s.url.replace("/?", "/api/scene?"), timeout=10) as answer:
                assert answer.status == 200
        assert servers[2].url.startswith(f"http://[::1]:{servers[2].port}/?token=")
        serving = [t for t in threading.enumerate() if t.name == "pipeline serve"]
        # daemon threads: Python exits when only they are left, so a script that never calls stop() ends
        assert len(serving) == 3 and all(t.daemon for t in serving)
    finally:
        for s in servers:
            s.stop()
    assert capfd.readouterr().err == ""

