"""Sign-in and sign-out. The token from `POST /api/auth/token` is kept in an HttpOnly,
SameSite=Strict cookie scoped to /dashboard (so other sites cannot send forms with it)."""

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from server.dashboard.api_client import ApiClient
from server.dashboard.context import PREFIX, TOKEN_COOKIE, render, signed_out
from server.dashboard.i18n import COOKIE as LANG_COOKIE
from server.dashboard.sign_in_limit import SignInLimit
from server.i18n import LANGUAGES

router = APIRouter(prefix=PREFIX, include_in_schema=False)


def _limit(request: Request) -> SignInLimit:
    if not hasattr(request.app.state, "dashboard_sign_in_limit"):
        request.app.state.dashboard_sign_in_limit = SignInLimit()
    return request.app.state.dashboard_sign_in_limit


@router.get("/sign-in")
def sign_in_page(request: Request, expired: int = 0) -> HTMLResponse:
    return render(request, "sign_in.html", message="sign_in.expired" if expired else None)


@router.post("/sign-in", response_model=None)
async def sign_in(request: Request) -> Response:
    form = await request.form()
    username, password = str(form.get("username", "")).strip(), str(form.get("password", ""))
    address = request.client.host if request.client else "unknown"
    limit = _limit(request)
    if limit.blocked(address):
        return render(request, "sign_in.html", status=429, message="sign_in.too_many", username=username)
    if not username or not password:
        return render(request, "sign_in.html", status=400, message="sign_in.missing", username=username)
    async with ApiClient(request.app, str(request.base_url)) as api:
        body = await api.sign_in(username, password)
    if body is None:
        limit.failed(address)
        return render(request, "sign_in.html", status=401, message="sign_in.failed", username=username)
    response = RedirectResponse(f"{PREFIX}/", status_code=303)
    # The cookie outlives the token by a day, so that a late visit can say "signed out: time passed".
    response.set_cookie(TOKEN_COOKIE, body["access_token"], max_age=int(body["expires_in"]) + 86400, path=PREFIX,
                        httponly=True, samesite="strict", secure=request.url.scheme == "https")
    return response


@router.post("/sign-out")
def sign_out(request: Request) -> RedirectResponse:
    return signed_out(request, expired=False)


@router.get("/language/{lang}")
def choose_language(lang: str, back: str = f"{PREFIX}/") -> RedirectResponse:
    """The language switch: remembered in a cookie; `back` must stay inside the dashboard."""
    target = back if back.startswith(f"{PREFIX}/") and "//" not in back else f"{PREFIX}/"
    response = RedirectResponse(target, status_code=303)
    if lang in LANGUAGES:
        response.set_cookie(LANG_COOKIE, lang, max_age=365 * 86400, path="/", samesite="lax")
    return response
