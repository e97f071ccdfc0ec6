"""`/capture`: the phone capture page (clients/phone_capture, built with npm into its `dist/`).

`GET /capture` is the page (a join link is `/capture?code=123456`; the session API's `join_url`,
`/join?code=…`, redirects here). `GET /capture/app/{file}` serves the built script, styles and the
on-phone pose model (MediaPipe's web solution, copied from the npm package by the build), so the
page needs nothing from the internet. When the page was not built, both answer 503 with a page that
says how to build it.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse

CLIENT_DIR = Path(__file__).resolve().parents[2] / "clients" / "phone_capture"
BUILD_DIR = Path(os.environ.get("TAISO_PHONE_PAGE_DIR") or CLIENT_DIR / "dist")
# mimetypes does not know these; a browser compiles wasm only with its own type.
MEDIA_TYPES = {
    ".wasm": "application/wasm",
    ".data": "application/octet-stream",
    ".binarypb": "application/octet-stream",
    ".tflite": "application/octet-stream",
    ".js": "text/javascript",
    ".css": "text/css",
    ".json": "application/json",
}
NO_STORE = {"Cache-Control": "no-cache"}
log = logging.getLogger(__name__)

NOT_BUILT = """<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>Taiso camera page not installed</title>
<style>body{font:1.4rem/1.5 system-ui,sans-serif;background:#000;color:#fff;margin:1.5rem}
code{background:#333;padding:0 .3em}</style></head>
<body><h1>The camera page is not installed on this server</h1>
<p>Please ask the person who runs the server to build it. They can run
<code>scripts/setup</code> (or <code>npm ci &amp;&amp; npm run build</code> in
<code>clients/phone_capture</code>) and then reload this page.</p>
<p lang="ja">このサーバーにはカメラ用ページがまだ入っていません。サーバーの担当者に
<code>scripts/setup</code> を実行してもらい、このページを読み込み直してください。</p></body></html>"""


def _not_built(missing: Path) -> HTMLResponse:
    """The build is missing: say so (the server's log names the path; the page, seen by anyone, does not)."""
    log.warning("the phone page is not built: %s is missing", missing)
    return HTMLResponse(NOT_BUILT, status_code=503, headers=NO_STORE)


def make_router(build_dir: Path = BUILD_DIR) -> APIRouter:
    """The page's routes, serving the build found in `build_dir`."""
    router = APIRouter(tags=["phone capture page"])
    root = build_dir.resolve()

    @router.get("/capture", include_in_schema=False, response_model=None)
    def page() -> FileResponse | HTMLResponse:
        index = root / "index.html"
        if not index.is_file():
            return _not_built(index)
        return FileResponse(index, media_type="text/html", headers=NO_STORE)

    @router.get("/capture/app/{name:path}", include_in_schema=False, response_model=None)
    def asset(name: str) -> FileResponse | HTMLResponse:
        if not (root / "index.html").is_file():
            return _not_built(root / "index.html")
        path = (root / name).resolve()
        if not path.is_relative_to(root) or not path.is_file():
            raise HTTPException(404, detail={"code": "not_found", "message": "No such file."})
        return FileResponse(path, media_type=MEDIA_TYPES.get(path.suffix), headers=NO_STORE)

    @router.get("/join", include_in_schema=False)
    def join_link(code: str = "") -> RedirectResponse:
        digits = "".join(c for c in code if c.isdigit())[:6]
        return RedirectResponse(f"/capture?code={digits}" if digits else "/capture", status_code=307)

    return router


router = make_router()
