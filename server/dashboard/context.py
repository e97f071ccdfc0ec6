"""What every dashboard page has: the signed-in person (from the API), their API client, the
language and the templates; and the `page` decorator that turns a sign-out or an API refusal into
the right page (sign-in again, "not found", "not allowed") instead of an error."""

import functools
import inspect
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

from fastapi import Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from jinja2 import Environment, FileSystemLoader, select_autoescape

from server.dashboard.api_client import ApiClient, ApiError, SignedOut
from server.dashboard.i18n import error_text, language, translator

TOKEN_COOKIE = "taiso_dashboard"
PREFIX = "/dashboard"
templates = Environment(
    loader=FileSystemLoader(Path(__file__).parent / "templates"),
    autoescape=select_autoescape(default=True, default_for_string=True),
)


@dataclass
class Page:
    request: Request
    api: ApiClient
    me: dict
    lang: str
    t: Callable[..., str]

    @property
    def is_admin(self) -> bool:
        return self.me["role"] == "admin"

    def render(self, name: str, status: int = 200, **values: Any) -> HTMLResponse:
        return render(self.request, name, status=status, me=self.me, **values)


def render(
    request: Request, name: str, status: int = 200, headers: dict[str, str] | None = None, **values: Any
) -> HTMLResponse:
    lang = language(request)
    body = templates.get_template(name).render(
        t=translator(lang),
        lang=lang,
        prefix=PREFIX,
        path=request.url.path,
        template_title=template_titles(lang),
        local_time=local_times(request.app.state.settings.time_zone),
        **values,
    )
    return HTMLResponse(body, status_code=status, headers={"Cache-Control": "no-store", **(headers or {})})


def local_times(zone: str) -> Callable[..., str]:
    """local_time(iso, minutes=True): a stored UTC time as the centre's clock shows it
    ("2026-12-20 09:30", or the date alone), in `zone` (IANA) or this machine's zone."""
    try:
        tz = ZoneInfo(zone) if zone else None
    except (ZoneInfoNotFoundError, ValueError):
        tz = None

    def local_time(value: str | None, minutes: bool = True) -> str:
        if not value:
            return "–"
        try:
            moment = datetime.fromisoformat(value)
        except ValueError:
            return value
        moment = (moment if moment.tzinfo else moment.replace(tzinfo=UTC)).astimezone(tz)
        return moment.strftime("%Y-%m-%d %H:%M" if minutes else "%Y-%m-%d")

    return local_time


def template_titles(lang: str) -> Callable[[str], str]:
    """An exercise template's title in `lang` (its file has en and ja), not its id (`arms_forward`)."""
    from server.estimation.templates import load_template

    def title(name: str) -> str:
        try:
            titles = load_template(name).title
        except KeyError:
            return name
        return titles.get(lang) or titles.get("en") or name

    return title


def signed_out(request: Request, expired: bool) -> RedirectResponse:
    response = RedirectResponse(f"{PREFIX}/sign-in" + ("?expired=1" if expired else ""), status_code=303)
    response.delete_cookie(TOKEN_COOKIE, path=PREFIX)
    return response


def without_cookie(request: Request) -> Response:
    """A request that came without the sign-in cookie. It may well exist: SameSite=Strict keeps the
    browser from sending it when another site links here (a top-level cross-site navigation). So the
    cookie is never deleted for its absence, and such a link (`Sec-Fetch-Site: cross-site`) gets a page
    that reloads the same address from here, a same-site navigation that carries the cookie."""
    if request.method == "GET" and request.headers.get("sec-fetch-site") == "cross-site":
        target = request.url.path + (f"?{request.url.query}" if request.url.query else "")
        return render(request, "same_site.html", target=target)
    return RedirectResponse(f"{PREFIX}/sign-in", status_code=303)


def page(handler: Callable[..., Awaitable[Response]]) -> Callable[..., Awaitable[Response]]:
    """Route handler taking a Page first; its other parameters stay FastAPI's path/query ones."""
    params = list(inspect.signature(handler).parameters.values())[1:]

    @functools.wraps(handler)
    async def wrapped(request: Request, **kwargs: Any) -> Response:
        token = request.cookies.get(TOKEN_COOKIE)
        if not token:
            return without_cookie(request)
        lang = language(request)
        t = translator(lang)
        me: dict | None = None
        address = request.client.host if request.client else "unknown"
        async with ApiClient(request.app, str(request.base_url), token, client_address=address) as api:
            try:
                me = await api.get("/api/me")
                return await handler(Page(request, api, me, lang, t), **kwargs)
            except SignedOut:
                return signed_out(request, expired=True)
            except ApiError as exc:
                status = exc.status if exc.status in (403, 404, 422, 503) else 400
                return render(request, "problem.html", status=status, me=me, message=error_text(t, exc.code))

    request_param = inspect.Parameter("request", inspect.Parameter.POSITIONAL_OR_KEYWORD, annotation=Request)
    # FastAPI reads the parameters from __signature__, which typeshed does not declare on functions
    wrapped.__signature__ = inspect.Signature([request_param, *params])  # type: ignore[attr-defined]
    return wrapped
