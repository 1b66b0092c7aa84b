"""The web app of ``pipeline serve``: JSON endpoints over one traced frame, and the page's static files.

Every answer comes from the :mod:`pipeline.debug` API that the prompt
(``pipeline debug``) uses: :class:`~pipeline.debug.steps.Stepper` for the
stages and their records, :func:`~pipeline.debug.steps.vertex`,
:func:`~pipeline.debug.steps.primitive` and :func:`~pipeline.debug.steps.pixel`
for the journeys and histories, :class:`~pipeline.debug.shader_steps.ShaderSession`
for stepping through GLSL, :mod:`pipeline.debug.frame_views` for the views of a
whole frame, and the prompt's own ``diff`` for the stage diff against llvmpipe. A mistake in a request (a stage that does not exist, a watch that
does not parse, a shader that runs past its time) answers 400 with the
library's one-line message as ``{"error": ...}``; a request without the token
answers 403.
"""

from __future__ import annotations

import base64
import io
import secrets
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, PlainTextResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles
from starlette.types import ASGIApp, Receive, Scope, Send

from pipeline.debug import steps
from pipeline.debug.frame_views import frame_view, heat_map
from pipeline.debug.session import Debugger
from pipeline.debug.shader_steps import ShaderSession
from pipeline.errors import InputError, PipelineError
from pipeline.images.files import png_bytes
from pipeline.scene.frame import Frame
from pipeline.serve.framebuffers import framebuffer_at
from pipeline.serve.plain import plain
from pipeline.serve.spaces import camera, object_spaces
from pipeline.serve.tables import PAGE, stage_table

STATIC = Path(__file__).parent / "static"
MOVES = ("step", "next", "finish", "back", "continue")


class TokenRequired:
    """Refuses (403) every request whose ``token`` query parameter or ``X-Pipeline-Token`` header is not the
    server's token, as Jupyter does, so another user of the machine cannot read the frame."""

    def __init__(self, app: ASGIApp, token: str) -> None:
        self.app, self.token = app, token

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http":
            request = Request(scope)
            given = request.query_params.get("token") or request.headers.get("x-pipeline-token") or ""
            if not secrets.compare_digest(given.encode(), self.token.encode()):
                await PlainTextResponse("403: open the address 'pipeline serve' printed, with its ?token=...",
                                        status_code=403)(scope, receive, send)
                return
        await self.app(scope, receive, send)


class Workbench:
    """The served frame and the one GLSL session the page steps through; one request at a time acts on them."""

    def __init__(self, frame: Frame) -> None:
        self.frame = frame
        self.lock = threading.Lock()
        self.session: ShaderSession | None = None
        self.target = ""                  # what the session runs: 'vertex 3 of cube', 'pixel (40, 30) of ball'

    def object(self, index: int):
        if not 0 <= index < len(self.frame.objects):
            raise InputError(f"object {index} does not exist; there are {len(self.frame.objects)} "
                             f"(0 to {len(self.frame.objects) - 1})")
        return self.frame.objects[index]

    def stepper(self, index: int, stage: str) -> steps.Stepper:
        stepper = steps.Stepper(self.object(index).trace)
        stepper.goto(stage)
        return stepper

    def start_shader(self, index: int | None, vertex: int | None, pixel: tuple[int, int] | None) -> None:
        """A session over the vertex shader for ``vertex`` of object ``index``, or over the fragment shader for
        the fragment drawn last on ``pixel`` (by the last object that shaded one there), as 'glsl' does."""
        if vertex is not None:
            o = self.object(index or 0)
            trace, shader = steps.shader_trace(o.call, o.trace, vertex=vertex), o.call.program.vertex
            self.target = f"vertex {vertex} of {o.name}"
        else:
            for o in reversed(self.frame.objects):
                try:
                    trace = steps.shader_trace(o.call, o.trace, pixel=pixel)
                except steps.NoFragment:             # no fragment of this object there; a timeout is not that
                    continue
                shader = o.call.program.fragment
                self.target = f"pixel ({pixel[0]}, {pixel[1]}) of {o.name}"
                break
            else:
                raise InputError(f"no object shaded a fragment at pixel ({pixel[0]}, {pixel[1]})")
        self.session = ShaderSession(trace, shader)

    def running(self) -> ShaderSession:
        if self.session is None:
            raise InputError("no GLSL session: start one for a vertex or a pixel")
        return self.session

    def shader_state(self) -> dict[str, Any]:
        s = self.running()
        step = s.current
        return {"target": self.target, "file": s.shader.source.name, "source": s.shader.source.text.splitlines(),
                "stage": s.shader.stage,
                "length": len(s.trace), "position": s.position, "line": step.line if step else None,
                "text": str(s), "stack": list(s.stack), "finished": s.finished, "at_breakpoint": s.at_breakpoint,
                "variables": plain(step.variables) if step else {}, "watches": plain(s.values()),
                "breakpoints": {str(k): (w.text if w is not None else None) for k, w in s.breakpoints.items()}}


def _int(request: Request, name: str, default: int | None = None) -> int:
    text = request.query_params.get(name)
    if text is None:
        if default is None:
            raise InputError(f"the request needs {name}=N")
        return default
    try:
        return int(text)
    except ValueError:
        raise InputError(f"{name} must be a whole number, got {text!r}") from None


def _path_int(request: Request, name: str) -> int:
    try:
        return int(request.path_params[name])
    except ValueError:
        raise InputError(f"{name} must be a whole number, got {request.path_params[name]!r}") from None


def _png_data(pixels) -> str:
    return "data:image/png;base64," + base64.b64encode(png_bytes(pixels)).decode()


def create_app(frame: Frame, token: str) -> Starlette:
    """The app serving ``frame`` (rendered with ``trace=True``) to requests that carry ``token``."""
    bench = Workbench(frame)

    def endpoint(handler: Callable[[Request], Any]) -> Callable[[Request], Any]:
        """A handler that returns JSON values (or a Response), run one at a time, its PipelineError as 400."""
        def run(request: Request) -> Response:
            try:
                with bench.lock:
                    result = handler(request)
            except PipelineError as exc:
                return JSONResponse({"error": str(exc)}, status_code=400)
            return result if isinstance(result, Response) else JSONResponse(result)
        return run

    page = (STATIC / "index.html").read_text(encoding="utf-8").replace("{{token}}", token)

    def index(request: Request) -> Response:
        return HTMLResponse(page)

    def scene(request: Request) -> dict[str, Any]:
        fb = frame.framebuffer
        return {"file": frame.scene.file if frame.scene else None, "time": frame.time,
                "width": fb.width, "height": fb.height,
                "objects": [{"index": i, "name": o.name, "counts": o.trace.counts, "mode": o.trace.primitives.mode,
                             "stages": steps.Stepper(o.trace).stages,
                             "vertex_shader": o.call.program.vertex.source.name,
                             "fragment_shader": o.call.program.fragment.source.name}
                            for i, o in enumerate(frame.objects)]}

    def stage(request: Request) -> dict[str, Any]:
        i, name = _path_int(request, "object"), request.path_params["stage"]
        stepper = bench.stepper(i, name)
        table = stage_table(stepper.record, _int(request, "offset", 0), _int(request, "limit", PAGE),
                            _int(request, "chunk", 0))
        return {"object": i, "stage": name, "stages": repr(stepper), **table}

    def framebuffer(request: Request) -> dict[str, Any]:
        i = _path_int(request, "object")
        fb = framebuffer_at(frame, i, request.query_params.get("stage", ""))
        return {"object": i, "written": fb.written, "depth_range": fb.depth_range, "covered": fb.covered is not None,
                "width": frame.framebuffer.width, "height": frame.framebuffer.height}

    def framebuffer_png(request: Request) -> Response:
        fb = framebuffer_at(frame, _path_int(request, "object"), request.query_params.get("stage", ""))
        return Response(fb.png(request.query_params.get("buffer", "color")), media_type="image/png",
                        headers={"Cache-Control": "no-store"})

    def value(request: Request) -> dict[str, Any]:
        fb = framebuffer_at(frame, _path_int(request, "object"), request.query_params.get("stage", ""))
        x, y = _int(request, "x"), _int(request, "y")
        h, w = fb.depth.shape
        if not (0 <= x < w and 0 <= y < h):
            raise InputError(f"pixel ({x}, {y}) is outside the {w} x {h} framebuffer")
        return {"x": x, "y": y, "color": plain(fb.color[y, x]), "depth": float(fb.depth[y, x])}

    def pixel(request: Request) -> dict[str, Any]:
        """What 'pixel X Y' prints: every object's fragments on the pixel, and the framebuffer's final value."""
        x, y = _int(request, "x"), _int(request, "y")
        fb = frame.framebuffer
        if not (0 <= x < fb.width and 0 <= y < fb.height):
            raise InputError(f"pixel ({x}, {y}) is outside the {fb.width} x {fb.height} framebuffer")
        histories = []
        for i, o in enumerate(frame.objects):
            history = steps.pixel(o.trace, x, y)
            if history.fragments:
                histories.append({"object": i, "name": o.name, "text": str(history), **plain(history)})
        return {"x": x, "y": y, "objects": histories, "color": plain(fb.color[y, x]), "depth": float(fb.depth[y, x])}

    def vertex(request: Request) -> dict[str, Any]:
        report = steps.vertex(bench.object(_path_int(request, "object")).trace, _path_int(request, "vertex"))
        return {"text": str(report), "index": report.index, "spaces": [[s, plain(p)] for s, p in report.spaces],
                "varyings": plain(report.varyings), "primitives": report.primitives}

    def primitive(request: Request) -> dict[str, Any]:
        report = steps.primitive(bench.object(_path_int(request, "object")).trace, _path_int(request, "primitive"))
        return {"text": str(report), **plain(report)}

    def spaces(request: Request) -> dict[str, Any]:
        i = _path_int(request, "object")
        bench.object(i)
        return object_spaces(frame, i)

    def camera_view(request: Request) -> dict[str, Any]:
        return camera(frame)

    def shader_start(request: Request) -> dict[str, Any]:
        if "vertex" in request.query_params:
            bench.start_shader(_int(request, "object", 0), _int(request, "vertex"), None)
        elif "x" in request.query_params:
            bench.start_shader(None, None, (_int(request, "x"), _int(request, "y")))
        else:
            raise InputError("start a GLSL session with object=N&vertex=I or x=X&y=Y (a pixel)")
        return bench.shader_state()

    def shader_state(request: Request) -> dict[str, Any]:
        return bench.shader_state()

    def shader_move(request: Request) -> dict[str, Any]:
        move = request.path_params["move"]
        if move not in MOVES:
            raise InputError(f"a GLSL session moves by {', '.join(MOVES)}, not {move!r}")
        session = bench.running()
        getattr(session, "continue_" if move == "continue" else move)()
        return bench.shader_state()

    def breakpoint_set(request: Request) -> dict[str, Any]:
        bench.running().break_at(_path_int(request, "line"), request.query_params.get("condition", "").strip() or None)
        return bench.shader_state()

    def breakpoint_clear(request: Request) -> dict[str, Any]:
        bench.running().clear(_path_int(request, "line"))
        return bench.shader_state()

    def watch_add(request: Request) -> dict[str, Any]:
        expression = request.query_params.get("expression", "").strip()
        if not expression:
            raise InputError("a watch needs expression=EXPR (GLSL names)")
        bench.running().watch(expression)
        return bench.shader_state()

    def view(request: Request) -> dict[str, Any]:
        """What 'view EXPR at LINE' shows: the expression over the frame, its legend, the fragments that reached it."""
        o = bench.object(_path_int(request, "object"))
        expression = request.query_params.get("expression", "").strip()
        if not expression:
            raise InputError("a frame view needs expression=EXPR (GLSL names)")
        result = frame_view(o.call, o.trace, expression, _int(request, "line"))
        return {"expression": expression, "line": result.line, "count": result.count, "legend": result.legend,
                "image": _png_data(result.image())}

    def heat(request: Request) -> dict[str, Any]:
        o = bench.object(_path_int(request, "object"))
        result = heat_map(o.call, o.trace)
        return {"table": result.table(), "lines": plain(result.lines), "image": _png_data(result.image())}

    def diff(request: Request) -> dict[str, Any]:
        """What 'diff' prints at a stage: the object's draw against llvmpipe, the stage's rows marked."""
        i = _path_int(request, "object")
        stepper = bench.stepper(i, request.query_params.get("stage", ""))
        out = io.StringIO()
        prompt = Debugger(frame, stdin=io.StringIO(), stdout=out)
        prompt.current = i
        prompt.steppers[i].goto(stepper.stage)
        prompt.do_diff("")
        title, *lines = out.getvalue().splitlines()
        return {"title": title, "rows": [{"text": line[2:], "marked": line.startswith("> ")} for line in lines]}

    def check(request: Request) -> dict[str, Any]:
        o = bench.object(_path_int(request, "object"))
        return {"findings": [{"text": str(f), **plain(f)} for f in steps.check_draw(o.call, o.trace)]}

    routes = [
        Route("/", index),
        Route("/api/scene", endpoint(scene)),
        Route("/api/camera", endpoint(camera_view)),
        Route("/api/pixel", endpoint(pixel)),
        Route("/api/objects/{object}/stages/{stage}", endpoint(stage)),
        Route("/api/objects/{object}/framebuffer", endpoint(framebuffer)),
        Route("/api/objects/{object}/framebuffer.png", endpoint(framebuffer_png)),
        Route("/api/objects/{object}/value", endpoint(value)),
        Route("/api/objects/{object}/vertices/{vertex}", endpoint(vertex)),
        Route("/api/objects/{object}/primitives/{primitive}", endpoint(primitive)),
        Route("/api/objects/{object}/spaces", endpoint(spaces)),
        Route("/api/objects/{object}/view", endpoint(view)),
        Route("/api/objects/{object}/heat", endpoint(heat)),
        Route("/api/objects/{object}/check", endpoint(check)),
        Route("/api/objects/{object}/diff", endpoint(diff)),
        Route("/api/shader", endpoint(shader_state)),
        Route("/api/shader/start", endpoint(shader_start), methods=["POST"]),
        Route("/api/shader/move/{move}", endpoint(shader_move), methods=["POST"]),
        Route("/api/shader/breakpoints/{line}", endpoint(breakpoint_set), methods=["PUT"]),
        Route("/api/shader/breakpoints/{line}", endpoint(breakpoint_clear), methods=["DELETE"]),
        Route("/api/shader/watches", endpoint(watch_add), methods=["POST"]),
        Mount("/static", StaticFiles(directory=STATIC)),
    ]
    return Starlette(routes=routes, middleware=[Middleware(TokenRequired, token=token)])
