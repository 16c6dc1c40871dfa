"""`hexgait view RUN_DIR`: a run's recorded motion in a web browser, for headless machines
(docs/viewer.md).

The 3D frames are MuJoCo's own offscreen renderer (`mujoco.Renderer` on EGL or OSMesa, as
`hexgait render`), drawn on demand for the sample the page asks for and sent as JPEG; the
page (web_view.html) is glue: play, pause, speed, a time scrubber, the recall / pattern / gait
of the moment and each foot's touch switch, from the motion's arrays sent once as JSON. The
server is the standard library's threaded http.server, bound to 127.0.0.1 unless told
otherwise. MuJoCo Studio's WebViewer was not used: it listens on every interface whatever it
is told and needs WebGL 2 with WebAssembly threads in the browser (docs/viewer.md)."""

from __future__ import annotations

import errno
import io
import json
import math
import os
import socket
import threading
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources

import numpy as np

from hexgait.names import LEGS
from hexgait.study.views.video import (
    CAMERAS,
    DEFAULT_SIZE,
    GAIT_RGB,
    RenderUnavailable,
    RunMotion,
    VideoError,
    _camera,
    offscreen_model,
)

DEFAULT_HOST, DEFAULT_PORT = "127.0.0.1", 8765
JPEG_QUALITY = 85
CACHE_FRAMES = 2000  # rendered JPEGs kept (~30 kB each at 640x480)


class ViewerError(VideoError):
    """A one-line reason the viewer cannot start (the port, the host, the motion)."""


class _Frames:
    """The JPEG of each motion sample, rendered in one thread of its own (a GL context
    belongs to the thread that made it) and kept in a bounded cache."""

    def __init__(self, rm: RunMotion, camera: str, size: tuple[int, int]):
        self._rm, self._camera_name, self._size = rm, camera, size
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="hexgait-view-gl")
        self._cache: OrderedDict[int, bytes] = OrderedDict()
        self._lock = threading.Lock()
        self._pool.submit(self._open).result()  # an unusable GL context fails here, at start

    def _open(self) -> None:
        import mujoco

        rm = self._rm
        width, height = self._size
        model = offscreen_model(rm, width, height, ViewerError)
        try:
            renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as exc:  # no EGL/OSMesa context on this machine
            raise RenderUnavailable(f"no OpenGL context with MUJOCO_GL="
                                    f"{os.environ.get('MUJOCO_GL', 'default')}: {exc}"
                                    ) from None
        # shadows and reflections cost a software renderer several times a frame's time
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self._mujoco, self._model, self._renderer = mujoco, model, renderer
        self._data = mujoco.MjData(model)
        self._cam = _camera(mujoco, self._camera_name, rm.qpos, rm.config.world.obstacles,
                            rm.config.start.heading_deg, float(model.vis.global_.fovy))

    def _draw(self, i: int) -> bytes:
        from PIL import Image

        mujoco, data = self._mujoco, self._data
        data.qpos[:] = self._rm.qpos[i]
        mujoco.mj_forward(self._model, data)
        if self._camera_name == "track":
            self._cam.lookat[:] = data.qpos[:3]
        self._renderer.update_scene(data, self._cam)
        buffer = io.BytesIO()
        Image.fromarray(self._renderer.render()).save(buffer, format="JPEG",
                                                      quality=JPEG_QUALITY)
        return buffer.getvalue()

    def jpeg(self, i: int) -> bytes:
        with self._lock:
            if i in self._cache:
                self._cache.move_to_end(i)
                return self._cache[i]
        image = self._pool.submit(self._draw, i).result()
        with self._lock:
            self._cache[i] = image
            while len(self._cache) > CACHE_FRAMES:
                self._cache.popitem(last=False)
        return image

    def close(self) -> None:
        def shut() -> None:
            renderer = getattr(self, "_renderer", None)
            if renderer is not None:
                renderer.close()

        self._pool.submit(shut).result()
        self._pool.shutdown()


def motion_json(rm: RunMotion) -> dict:
    """What the page needs besides the frames: the sample times, the labels and gaits from
    when they hold, each foot's touch switch (None where the source has none)."""
    turning = rm.turning
    return {
        "title": rm.title, "note": rm.note,
        "t": [round(float(x), 6) for x in rm.t],
        "label_t": [round(float(x), 6) for x in rm.label_t],
        "labels": list(rm.labels), "gaits": list(rm.gaits),
        "family": ["turning" if g in turning else "forward" if g else "" for g in rm.gaits],
        "colours": {k: "#" + "".join(f"{c:02x}" for c in v) for k, v in GAIT_RGB.items()},
        "legs": list(LEGS),
        "contact": (None if rm.contact is None
                    else np.asarray(rm.contact, dtype=int).tolist()),
    }


def _handler(page: bytes, meta: bytes, frames: _Frames, n: int):
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args) -> None:  # quiet: the command prints its URL only
            pass

        def _send(self, code: int, body: bytes, kind: str, cache: bool = False) -> None:
            self.send_response(code)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "max-age=3600" if cache else "no-store")
            self.end_headers()
            self.wfile.write(body)

        def do_GET(self) -> None:
            path = self.path.split("?", 1)[0]
            if path in ("/", "/index.html"):
                self._send(200, page, "text/html; charset=utf-8")
            elif path == "/motion.json":
                self._send(200, meta, "application/json")
            elif path.startswith("/frame/") and path.endswith(".jpg"):
                text = path[len("/frame/"):-len(".jpg")]
                if not text.isdigit() or not int(text) < n:
                    self._send(404, b"no such frame", "text/plain")
                    return
                try:
                    body = frames.jpeg(int(text))
                except Exception as exc:  # a frame that cannot be drawn: say so, keep serving
                    self._send(500, f"{type(exc).__name__}: {exc}".encode(), "text/plain")
                    return
                self._send(200, body, "image/jpeg", cache=True)
            else:
                self._send(404, b"not found", "text/plain")

    return Handler


class _Server(ThreadingHTTPServer):
    daemon_threads = True  # a browser's open connection must not keep the process alive


class _Server6(_Server):
    address_family = socket.AF_INET6  # --host ::1 and other IPv6 addresses


@dataclass
class RunningViewer:
    """A viewer serving in a thread of its own: open `url`; `stop()` ends it (also as a
    context manager)."""

    url: str
    _server: _Server = field(repr=False)
    _thread: threading.Thread = field(repr=False)
    _frames: _Frames = field(repr=False)

    def stop(self) -> None:
        self._server.shutdown()
        self._server.server_close()
        self._thread.join()
        self._frames.close()

    def wait(self) -> None:
        """Block until the server stops (Ctrl-C raises KeyboardInterrupt here)."""
        while self._thread.is_alive():
            self._thread.join(0.5)

    def __enter__(self) -> RunningViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def start_viewer(rm: RunMotion, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 camera: str = "track", size: tuple[int, int] = DEFAULT_SIZE
                 ) -> RunningViewer:
    """Serve `rm` at http://host:port/ (port 0: any free one) from a background thread and
    return its URL and stop handle. MUJOCO_GL must name a working backend before mujoco is
    imported (`video.gl_backend()`); ViewerError / RenderUnavailable (one line) otherwise."""
    if camera not in CAMERAS:
        raise ViewerError(f"--camera {camera}: one of {', '.join(CAMERAS)}")
    if not 0 <= port <= 65535:
        raise ViewerError(f"--port {port}: a TCP port, 0 to 65535 (0: any free one)")
    n = len(rm.t)
    if n == 0:
        raise ViewerError("the run has no motion samples to show")
    try:
        server = (_Server6 if ":" in host else _Server)((host, port), BaseHTTPRequestHandler)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise ViewerError(f"--port {port}: already in use on {host}; choose another, or "
                              "--port 0 for any free one") from None
        if exc.errno in (errno.EACCES, errno.EPERM):
            raise ViewerError(f"--port {port}: not allowed on {host} ({exc.strerror}); "
                              "choose one above 1023") from None
        raise ViewerError(f"--host {host}: cannot listen there ({exc.strerror or exc})"
                          ) from None
    try:
        frames = _Frames(rm, camera, size)
    except BaseException:
        server.server_close()
        raise
    page = resources.files("hexgait.study.views").joinpath("web_view.html").read_bytes()
    meta = json.dumps(motion_json(rm), allow_nan=False).encode()
    server.RequestHandlerClass = _handler(page, meta, frames, n)
    thread = threading.Thread(target=server.serve_forever, name="hexgait-view-http",
                              daemon=True)
    thread.start()
    bound_host, bound_port = server.server_address[:2]
    shown = f"[{bound_host}]" if ":" in str(bound_host) else bound_host
    return RunningViewer(f"http://{shown}:{bound_port}/", server, thread, frames)


def duration_text(rm: RunMotion) -> str:
    """`12.3 s, 615 samples` for the command's line."""
    span = float(rm.t[-1] - rm.t[0]) if len(rm.t) else 0.0
    return f"{span:.1f} s, {len(rm.t)} samples" if math.isfinite(span) else ""
