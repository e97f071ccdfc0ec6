"""REST API routers, one module per resource."""

from fastapi import APIRouter

from server.api import auth, displays, participants, sessions, staff, templates

router = APIRouter()
for module in (auth, staff, participants, sessions, templates, displays):
    router.include_router(module.router)
