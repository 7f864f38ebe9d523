"""Serving the studio in a test: a copy of an animation, the studio on it from a thread, a socket client."""

from __future__ import annotations

import asyncio
import json
import shutil
from pathlib import Path
from typing import Any, Callable

import aiohttp

from servotween.controller.document.bundled import bundled_path
from servotween.controller.session.session import connect, load_robot
from servotween.controller.studio.server import Options, Served, Studio

DEMO = bundled_path("animations/demo.yaml")


def studio_on(path: Path, robot: str = "arm", options: Options | None = None, fast: bool = False) -> Served:
    """The studio on ``path`` served from a thread (live mode on the simulated ``robot``)."""
    config = load_robot(robot)
    return Served(Studio(path, config, lambda: connect(config, fast=fast), options or Options()))


def copy_of_demo(folder: Path, name: str = "demo.yaml") -> Path:
    path = folder / name
    shutil.copy(DEMO, path)
    return path


def socket_url(served: Served) -> str:
    return served.url.replace("http://", "ws://").replace("/?token=", "/ws?token=")


async def talk(served: Served, messages: list[dict[str, Any]], until: str | Callable[[dict[str, Any]], bool],
               origin: str | None = None, timeout: float = 20.0) -> list[dict[str, Any]]:
    """Open the socket, read the first model, send ``messages`` one by one, and collect what comes back until
    a message of type ``until`` (or one ``until`` accepts) follows the last one (text messages only)."""
    done = until if callable(until) else (lambda m: m["type"] == until)
    origin = origin or served.url.split("/?")[0]
    got: list[dict[str, Any]] = []
    async with aiohttp.ClientSession() as http:
        async with http.ws_connect(socket_url(served), origin=origin) as ws:
            first = await _text(ws, timeout)
            got.append(first)
            for m in messages:
                await ws.send_str(json.dumps(m))
            while True:
                message = await _text(ws, timeout)
                got.append(message)
                if done(message):
                    return got


async def _text(ws: aiohttp.ClientWebSocketResponse, timeout: float) -> dict[str, Any]:
    while True:
        msg = await asyncio.wait_for(ws.receive(), timeout)
        if msg.type == aiohttp.WSMsgType.TEXT:
            return json.loads(msg.data)
        if msg.type in (aiohttp.WSMsgType.CLOSE, aiohttp.WSMsgType.CLOSED, aiohttp.WSMsgType.ERROR):
            raise ConnectionError("the socket closed")
