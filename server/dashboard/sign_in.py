"""Sign-in and sign-out. The token from `POST /api/auth/token` is kept in an HttpOnly,
SameSite=Strict cookie scoped to /dashboard (so other sites cannot send forms with it); signing
out revokes it in the API (`DELETE /api/auth/token`). Wrong passwords are limited by the API
(server/api/sign_in_limit.py), which sees the browser's own address."""

import contextlib

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from server.dashboard.api_client import ApiClient, ApiError, SignedOut
from server.dashboard.context import PREFIX, TOKEN_COOKIE, render, signed_out
from server.dashboard.i18n import COOKIE as LANG_COOKIE
from server.i18n import LANGUAGES

router = APIRouter(prefix=PREFIX, include_in_schema=False)


def _address(request: Request) -> str:
    return request.client.host if request.client else "unknown"


@router.get("/sign-in")
def sign_in_page(request: Request, expired: int = 0) -> HTMLResponse:
    return render(request, "sign_in.html", message="sign_in.expired" if expired else None)


@router.post("/sign-in", response_model=None)
async def sign_in(request: Request) -> Response:
    form = await request.form()
    username, password = str(form.get("username", "")).strip(), str(form.get("password", ""))
    if not username or not password:
        return render(request, "sign_in.html", status=400, message="sign_in.missing", username=username)
    async with ApiClient(request.app, str(request.base_url), client_address=_address(request)) as api:
        try:
            body = await api.sign_in(username, password)
        except ApiError as exc:
            if exc.status == 503:  # the database is away or refuses writes: the API's own sentence
                return render(
                    request,
                    "sign_in.html",
                    status=503,
                    message="error.database_unavailable",
                    username=username,
                    headers={"Retry-After": exc.retry_after or "5"},
                )
            if exc.status != 429:
                raise
            return render(
                request,
                "sign_in.html",
                status=429,
                message="sign_in.too_many",
                username=username,
                headers={"Retry-After": exc.retry_after or "60"},
            )
    if body is None:
        return render(request, "sign_in.html", status=401, message="sign_in.failed", username=username)
    response = RedirectResponse(f"{PREFIX}/", status_code=303)
    # The cookie outlives the token by a day, so that a late visit can say "signed out: time passed".
    response.set_cookie(
        TOKEN_COOKIE,
        body["access_token"],
        max_age=int(body["expires_in"]) + 86400,
        path=PREFIX,
        httponly=True,
        samesite="strict",
        secure=request.url.scheme == "https",
    )
    return response


@router.post("/sign-out")
async def sign_out(request: Request) -> RedirectResponse:
    token = request.cookies.get(TOKEN_COOKIE)
    if token:
        async with ApiClient(request.app, str(request.base_url), token, client_address=_address(request)) as api:
            with contextlib.suppress(SignedOut):  # expired or revoked already: nothing left to revoke
                await api.call("DELETE", "/api/auth/token")
    return signed_out(request, expired=False)


@router.get("/language/{lang}")
def choose_language(lang: str, back: str = f"{PREFIX}/") -> RedirectResponse:
    """The language switch: remembered in a cookie; `back` must stay inside the dashboard."""
    target = back if back.startswith(f"{PREFIX}/") and "//" not in back else f"{PREFIX}/"
    response = RedirectResponse(target, status_code=303)
    if lang in LANGUAGES:
        response.set_cookie(LANG_COOKIE, lang, max_age=365 * 86400, path="/", samesite="lax")
    return response
