"""REST API routers, one module per resource."""

from fastapi import APIRouter

from server.api import auth, displays, participants, sessions, staff, templates, visitors

router = APIRouter()
for module in (auth, staff, participants, sessions, templates, displays, visitors):
    router.include_router(module.router)
