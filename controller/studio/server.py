"""The studio's web server: the page, its WebSocket and a small HTTP API, on aiohttp.

Security: the server listens on 127.0.0.1 unless told otherwise; every request (the page, its files, the API,
the socket) must carry the random token printed in the URL (``?token=…``), else it gets 403; the ``Host`` a
request names must be the server's (a page elsewhere cannot reach it by a DNS name that points here), and a
WebSocket whose ``Origin`` is not the server's own is refused (403). Nothing the page sends moves the robot
except through the session (:mod:`.live`), whose safety filter limits every command.

The socket carries JSON messages both ways and, from the server, the robot view's frames (binary: an 8-byte
little-endian float, the animation time shown or -1 for the live robot, then a JPEG). From the page:

- ``edit`` (``id``, ``edits``: see :func:`~.editor.apply_edits`), ``undo``, ``redo``;
- ``save`` (``as``: a new file's name, for a bundled template), ``take_disk``, ``keep_mine`` (a conflict);
- ``view`` (``time``): the robot view shows the pose at that time;
- ``live`` (``on``), and with it ``seek`` (``time``), ``play`` (``time``, ``speed``, ``loop``: [from, to] or
  null), ``pause``, ``speed`` (``speed``).

To the page: ``model`` (the scene, :func:`~.scene.scene`, and the editor's state; ``id`` of the edit it
answers), ``state`` (the editor's state alone), ``error`` (``id``, ``error``: one line), ``notice`` (one line),
``live`` (``on``, ``status``, ``message``).
"""

from __future__ import annotations

import asyncio
import hmac
import json
import secrets
import struct
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Awaitable, Callable

from aiohttp import WSMsgType, web

from servotween.controller.document.config import RobotConfig
from servotween.controller.document.source import read_text
from servotween.controller.document.watch import DocumentWatch, Rejected
from servotween.controller.errors import UserError
from servotween.controller.session.backends import make_twin
from servotween.controller.session.session import Infeasible, Session
from servotween.controller.terms import to_si

from .editor import Editor
from .live import Live
from .scene import Checked, check, scene
from .view import RobotView

DEFAULT_HOST = "127.0.0.1"
VIEW_FPS = 30.0
"""The robot view's frame rate while the robot is live (the measured pose, polled)."""
WATCH_POLL = 0.1
"""How often (s) the file watch is looked at."""
LIVE_POLL = 0.05
"""How often (s) the live robot's status is sent to the page while it plays."""
STATIC = "static"


@dataclass(frozen=True)
class Options:
    """How the studio serves.

    Attributes:
        host: the address to listen on (127.0.0.1 unless the user asks otherwise).
        port: the TCP port (0: any free one).
        robot_port: the Dynamixel port live mode drives (None: the config's robot).
    """

    host: str = DEFAULT_HOST
    port: int = 0
    robot_port: str | None = None


class Studio:
    """One animation file open in the studio, and the robot it is for.

    Args:
        path: the animation file.
        config: the robot config.
        connect: opens the robot's session for live mode (called on first use).
        options: where it serves.
    """

    def __init__(self, path: str | Path, config: RobotConfig, connect: Callable[[], Session],
                 options: Options = Options()):
        self.config, self.options = config, options
        self.twin = make_twin(config)
        if self.twin is not None:
            self.twin.remember()            # each edit re-checks: only the samples it changed are computed again
        self.editor: Editor[Checked] = Editor(path, config.rate_hz, self._check)
        self.token = secrets.token_urlsafe(24)
        self._connect = connect
        self._view_thread = ThreadPoolExecutor(1, thread_name_prefix="servotween-view")
        self._live_thread = ThreadPoolExecutor(1, thread_name_prefix="servotween-live")
        self._model_thread = ThreadPoolExecutor(1, thread_name_prefix="servotween-model")
        self._view: RobotView | None = None
        self.view_error: str | None = None
        self.live: Live | None = None
        self.live_on = False
        self.clients: set[_Client] = set()
        self._watch: DocumentWatch | None = None
        self._watched: Path | None = None
        self.port = 0
        self.address: tuple = ()
        self.url = ""

    # ----------------------------------------------------------------------------------------- the model
    def _check(self, text: str, path: Path) -> Checked:
        from servotween.controller.document.animation import parse_animation_text

        return check(parse_animation_text(text, path), self.config, self.twin)

    def model(self, answer: int | None = None, notice: str | None = None) -> dict[str, Any]:
        """The ``model`` message: the scene and the editor's state."""
        return {"type": "model", "id": answer, "scene": scene(self.editor.loaded, self.config),
                "state": self.state(), "notice": notice}

    def state(self) -> dict[str, Any]:
        e = self.editor
        conflict = ({"error": e.conflict.error} if e.conflict is not None else None)
        return {"file": e.name, "path": str(e.path), "dirty": e.dirty, "template": e.template,
                "can_undo": e.can_undo, "can_redo": e.can_redo, "conflict": conflict,
                "view_error": self.view_error, "live": self.live_on}

    # ----------------------------------------------------------------------------------------- the view
    def frame(self, time_s: float | None) -> bytes:
        """The robot view at animation time ``time_s`` (None: the live robot's measured pose), in the view's
        thread."""
        view = self._robot_view()
        if time_s is None:
            pose = self._measured()
        else:
            c = self.editor.loaded
            t = min(max(float(time_s), c.motion.span[0]), c.motion.span[1])
            values = c.motion.sample(t)
            scale = to_si([s.kind for s in self._specs(c.motion.joints)], c.anim.units)
            pose = {j: float(v * k) for j, v, k in zip(c.motion.joints, values, scale)}
        view.pose(pose)
        return struct.pack("<d", -1.0 if time_s is None else float(time_s)) + view.jpeg()

    def _specs(self, joints: tuple[str, ...]) -> list:
        specs = {s.name: s for s in self.editor.loaded.report.specs}
        return [specs[j] for j in joints]

    def _measured(self) -> dict[str, float]:
        live = self.live
        if live is None or live.session is None:
            return {}
        position = live.measured()
        if position is None:
            return {}
        return dict(zip(live.session.joints, map(float, position)))

    def _robot_view(self) -> RobotView:
        if self._view is None:
            try:
                self._view = RobotView(self.config)
            except UserError as e:
                self.view_error = str(e)
                raise
        return self._view

    # ----------------------------------------------------------------------------------------- serving
    def app(self) -> web.Application:
        app = web.Application(middlewares=[self._guard])
        app.router.add_get("/", self._page)
        app.router.add_get("/ws", self._socket)
        app.router.add_get("/api/scene", self._api_scene)
        app.router.add_get("/api/frame", self._api_frame)
        app.router.add_get("/static/{name}", self._static)
        app.on_shutdown.append(self._shutdown)
        return app

    async def start(self) -> web.AppRunner:
        """Listen (on ``options.host``, ``options.port``); the URL to open is :attr:`url` afterwards."""
        runner = web.AppRunner(self.app(), access_log=None)
        await runner.setup()
        site = web.TCPSite(runner, self.options.host, self.options.port)
        await site.start()
        self.address = tuple(runner.addresses[0])
        self.port = int(self.address[1])
        host = self.options.host if ":" not in self.options.host else f"[{self.options.host}]"
        self.url = f"http://{host}:{self.port}/?token={self.token}"
        loop = asyncio.get_running_loop()
        self._tasks = [loop.create_task(self._watching()), loop.create_task(self._live_status())]
        return runner

    def allowed_hosts(self) -> set[str]:
        """The ``Host`` values a request may name: the address served on (and localhost for 127.0.0.1)."""
        names = {self.options.host}
        if self.options.host in ("127.0.0.1", "localhost", "::1"):
            names |= {"127.0.0.1", "localhost", "[::1]"}
        elif ":" in self.options.host:
            names.add(f"[{self.options.host}]")
        return {f"{n}:{self.port}" for n in names}

    @web.middleware
    async def _guard(self, request: web.Request, handler: Callable[[web.Request], Awaitable[web.StreamResponse]]
                     ) -> web.StreamResponse:
        token = request.query.get("token", "")
        if not hmac.compare_digest(token.encode(), self.token.encode()):
            return web.Response(status=403, text="servotween studio: open the URL the studio printed (it carries "
                                "the token every request needs)\n")
        if self.options.host not in ("0.0.0.0", "::") and request.host not in self.allowed_hosts():
            return web.Response(status=403, text=f"servotween studio: not served as {request.host}\n")
        response = await handler(request)
        response.headers["Content-Security-Policy"] = (
            "default-src 'self'; img-src 'self' blob: data:; style-src 'self'; script-src 'self'; "
            f"connect-src 'self' ws://{request.host}; frame-ancestors 'none'")
        response.headers["Cache-Control"] = "no-store"
        response.headers["X-Content-Type-Options"] = "nosniff"
        return response

    async def _page(self, request: web.Request) -> web.Response:
        html = _static_text("index.html").replace("{{TOKEN}}", self.token)
        return web.Response(text=html, content_type="text/html")

    async def _static(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        types = {".js": "text/javascript", ".css": "text/css", ".png": "image/png", ".svg": "image/svg+xml"}
        kind = types.get(Path(name).suffix)
        if kind is None or "/" in name or name.startswith("."):
            raise web.HTTPNotFound()
        try:
            data = resources.files(__package__).joinpath(STATIC).joinpath(name).read_bytes()
        except (FileNotFoundError, IsADirectoryError):
            raise web.HTTPNotFound() from None
        return web.Response(body=data, content_type=kind)

    async def _api_scene(self, request: web.Request) -> web.Response:
        return web.json_response(self.model())

    async def _api_frame(self, request: web.Request) -> web.Response:
        try:
            t = float(request.query.get("time", "0"))
            data = await self._in(self._view_thread, self.frame, t)
        except (ValueError, UserError) as e:
            return web.Response(status=400, text=f"servotween studio: {e}\n")
        return web.Response(body=data[8:], content_type="image/jpeg")

    async def _socket(self, request: web.Request) -> web.StreamResponse:
        origin = request.headers.get("Origin", "")
        if origin.removeprefix("http://") not in self.allowed_hosts():
            return web.Response(status=403, text="servotween studio: a socket from another origin is refused\n")
        ws = web.WebSocketResponse(heartbeat=30.0, max_msg_size=1 << 20)
        await ws.prepare(request)
        client = _Client(ws, lambda: self.live_on)
        self.clients.add(client)
        sender = asyncio.get_running_loop().create_task(self._frames(client))
        try:
            await ws.send_json(await self._in(self._model_thread, self.model))
            async for msg in ws:
                if msg.type != WSMsgType.TEXT:
                    continue
                try:
                    message = json.loads(msg.data)
                except ValueError:
                    continue
                if isinstance(message, dict):
                    await self._handle(client, message)
        finally:
            sender.cancel()
            self.clients.discard(client)
        return ws

    # ----------------------------------------------------------------------------------------- messages
    async def _handle(self, client: _Client, m: dict[str, Any]) -> None:
        kind = m.get("type")
        if kind == "view":
            if isinstance(m.get("time"), (int, float)):
                client.want(float(m["time"]))
            return
        if kind in ("edit", "undo", "redo", "save", "take_disk", "keep_mine"):
            await self._edit(client, kind, m)
        elif kind in ("live", "seek", "play", "pause", "speed"):
            await self._live(client, kind, m)

    async def _edit(self, client: _Client, kind: str, m: dict[str, Any]) -> None:
        answer = m.get("id") if isinstance(m.get("id"), int) else None
        before = self.editor.text

        def run() -> tuple[dict[str, Any] | None, str | None]:
            """The edit, then (its notice, and the model's JSON text when the text changed: serialised here,
            off the event loop)."""
            notice = change()
            return notice, (json.dumps(self.model(answer)) if self.editor.text != before else None)

        def change() -> dict[str, Any] | None:
            e = self.editor
            if kind == "edit":
                e.apply(m.get("edits"))                                   # type: ignore[arg-type]
            elif kind == "undo":
                e.undo()
            elif kind == "redo":
                e.redo()
            elif kind == "save":
                saved = e.save(m.get("as") if isinstance(m.get("as"), str) else None)
                self._rewatch()
                return {"type": "notice", "notice": f"saved {saved}"}
            elif kind == "take_disk":
                e.take_disk()
            else:
                e.keep_mine()
            return None

        try:
            notice, model = await self._in(self._model_thread, run)
        except UserError as e:
            await client.ws.send_json({"type": "error", "id": answer, "error": str(e), "state": self.state()})
            return
        if model is not None:
            await self._send(model)
            for other in self.clients:
                other.refresh()
            await self._follow()
        else:
            await self._broadcast({"type": "state", "id": answer, "state": self.state()})
        if notice is not None:
            await client.ws.send_json(notice)

    async def _broadcast(self, message: dict[str, Any]) -> None:
        await self._send(json.dumps(message))

    async def _send(self, data: str) -> None:
        """A message's JSON text to every page."""
        for client in list(self.clients):
            if not client.ws.closed:
                await client.ws.send_str(data)

    # ----------------------------------------------------------------------------------------- live
    async def _live(self, client: _Client, kind: str, m: dict[str, Any]) -> None:
        message: str | None = None
        try:
            message = await self._in(self._live_thread, self._live_control, kind, m)
        except Infeasible as refused:
            message = f"live: not played: {refused.report.summary()} (the violations are marked)"
            await self._in(self._live_thread, self._live_off)
        except (UserError, RuntimeError, ValueError) as e:
            message = f"live: {e}"
            if kind == "live":
                await self._in(self._live_thread, self._live_off)
        for other in self.clients:
            other.refresh()
        await self._broadcast({"type": "live", "on": self.live_on, "status": self._live_state(),
                               "message": message, "state": self.state()})

    def _live_control(self, kind: str, m: dict[str, Any]) -> str | None:
        """A live control, in the live thread."""
        c = self.editor.loaded
        if kind == "live":
            if not m.get("on"):
                self._live_off()
                return "live: off (the robot holds where it is)"
            if self.live is None:
                self.live = Live(self._connect, c.anim, c.motion.span)
            self.live.follow(c.anim, c.motion.span)            # edited while it was off
            self.live.seek(_number(m.get("time"), c.motion.span[0]))
            self.live_on = True
            return "live: on: the robot follows the playhead"
        if not self.live_on or self.live is None:
            return None
        live = self.live
        if kind == "seek":
            live.seek(_number(m.get("time"), c.motion.span[0]))
        elif kind == "play":
            loop = m.get("loop")
            section = (float(loop[0]), float(loop[1])) if isinstance(loop, list) and len(loop) == 2 else None
            live.play(_number(m.get("time"), c.motion.span[0]), _number(m.get("speed"), 1.0), section)
        elif kind == "pause":
            live.pause()
        elif kind == "speed":
            live.set_speed(_number(m.get("speed"), 1.0))
        return None

    def _live_off(self) -> None:
        self.live_on = False
        if self.live is not None:
            self.live.stop()

    def _live_state(self) -> dict[str, object] | None:
        return self.live.status() if self.live is not None and self.live_on else None

    async def _follow(self) -> None:
        """The animation changed: a live playback follows it."""
        if not (self.live_on and self.live is not None):
            return
        c = self.editor.loaded
        live = self.live
        try:
            await self._in(self._live_thread, live.follow, c.anim, c.motion.span)
        except Infeasible as refused:
            await self._in(self._live_thread, self._live_off)
            await self._broadcast({"type": "live", "on": False, "status": None, "state": self.state(),
                                   "message": f"live: off: the edit is not played: {refused.report.summary()}"})

    async def _live_status(self) -> None:
        """While live, the robot's status to every page."""
        while True:
            await asyncio.sleep(LIVE_POLL)
            live = self.live
            if not self.live_on or live is None or not self.clients:
                continue
            failure, live.failure = live.failure, None
            status = live.status()
            message = f"live: off: {failure}" if failure else None
            if failure:
                await self._in(self._live_thread, self._live_off)
            await self._broadcast({"type": "live", "on": self.live_on, "status": status, "message": message})

    # ----------------------------------------------------------------------------------------- frames
    async def _frames(self, client: _Client) -> None:
        """Send the robot view to one page: each time asked for (the latest, once), or the live robot."""
        while True:
            wanted = await client.next()
            if wanted is None:
                await asyncio.sleep(1.0 / VIEW_FPS)
            try:
                data = await self._in(self._view_thread, self.frame, wanted)
            except UserError as e:
                await client.ws.send_json({"type": "state", "id": None, "state": self.state(), "view_error": str(e)})
                return
            if client.ws.closed:
                return
            await client.ws.send_bytes(data)

    # ----------------------------------------------------------------------------------------- the disk
    def _rewatch(self) -> None:
        """Watch the file edited (again, after a save as a new file)."""
        path = self.editor.path
        if self._watched == path.resolve():
            return
        if self._watch is not None:
            self._watch.stop()
        self._watch = None
        if self.editor.template:
            self._watched = path.resolve()
            return
        watch = DocumentWatch({"animation": (path, read_text)})
        watch.start()
        self._watch, self._watched = watch, path.resolve()

    async def _watching(self) -> None:
        await self._in(self._model_thread, self._rewatch)
        while True:
            await asyncio.sleep(WATCH_POLL)
            watch = self._watch
            if watch is None:
                continue
            for item in watch.poll():
                if isinstance(item, Rejected):
                    await self._broadcast({"type": "notice", "notice": f"the file on disk: {item.error}"})
                    continue
                await self._disk(item.value)

    async def _disk(self, text: str) -> None:
        what = await self._in(self._model_thread, self.editor.disk_changed, text)
        if what == "reloaded":
            await self._broadcast(await self._in(self._model_thread, self.model, None,
                                                 "reloaded: the file changed on disk"))
            await self._follow()
        elif what in ("conflict", "invalid"):
            await self._broadcast({"type": "state", "id": None, "state": self.state()})

    # ----------------------------------------------------------------------------------------- the end
    async def _shutdown(self, app: web.Application) -> None:
        for client in list(self.clients):
            await client.ws.close()

    def close(self) -> None:
        """Stop watching, stop a live playback (the robot ramps to rest), release the robot and the view (after
        the server has stopped)."""
        self._model_thread.shutdown(wait=True)              # no edit (nor a new watch) under way
        if self._watch is not None:
            self._watch.stop()
        self._live_thread.submit(self._close_live).result()
        if self._view is not None:
            self._view_thread.submit(self._view.close).result()
        for pool in (self._view_thread, self._live_thread, self._model_thread):
            pool.shutdown(wait=True)

    def _close_live(self) -> None:
        if self.live is not None:
            self.live.close()

    @staticmethod
    async def _in(pool: ThreadPoolExecutor, fn: Callable[..., Any], *args: Any) -> Any:
        return await asyncio.get_running_loop().run_in_executor(pool, fn, *args)


class _Client:
    """One page: the robot view time it last asked for.

    Args:
        ws: its socket.
        live: whether the view shows the live robot (then every frame is drawn anew).
    """

    def __init__(self, ws: web.WebSocketResponse, live: Callable[[], bool]):
        self.ws, self._live = ws, live
        self._wanted: float | None = None
        self._sent: float | None = None
        self._changed = asyncio.Event()

    def want(self, t: float) -> None:
        self._wanted = t
        self._changed.set()

    def refresh(self) -> None:
        """The animation (or live mode) changed: the view is drawn again."""
        self._sent = None
        self._changed.set()

    async def next(self) -> float | None:
        """The next time to draw (waits until there is one not drawn yet); None: the live robot, now."""
        while True:
            if self._live():
                return None
            await self._changed.wait()
            self._changed.clear()
            if self._wanted is not None and self._wanted != self._sent:
                self._sent = self._wanted
                return self._wanted


def _number(value: Any, default: float) -> float:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else default


def _static_text(name: str) -> str:
    return resources.files(__package__).joinpath(STATIC).joinpath(name).read_text(encoding="utf-8")


def serve(studio: Studio, on_ready: Callable[[str], None]) -> None:
    """Run the studio until Ctrl-C (KeyboardInterrupt); ``on_ready`` is given the URL once it listens. Closes the
    studio after."""

    async def main() -> None:
        runner = await studio.start()
        on_ready(studio.url)
        try:
            await asyncio.Event().wait()
        finally:
            await runner.cleanup()

    try:
        asyncio.run(main())
    finally:
        studio.close()


class Served:
    """The studio served from a thread of its own (for scripts, tests and benchmarks): :attr:`url` to open,
    :meth:`close` to stop (a context manager)."""

    def __init__(self, studio: Studio):
        import threading

        self.studio = studio
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="servotween-studio", daemon=True)
        self._thread.start()
        try:
            self._runner = asyncio.run_coroutine_threadsafe(studio.start(), self._loop).result(30)
        except BaseException:
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(10)
            self._loop.close()
            studio.close()
            raise
        self.url = studio.url

    def __enter__(self) -> Served:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._loop.is_closed():
            return
        asyncio.run_coroutine_threadsafe(self._runner.cleanup(), self._loop).result(10)

        async def finish() -> None:                 # cancelled, and run until they have taken it
            tasks = list(getattr(self.studio, "_tasks", []))
            for task in tasks:
                task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)

        asyncio.run_coroutine_threadsafe(finish(), self._loop).result(10)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10)
        self._loop.close()
        self.studio.close()
