"""Web pages and files the server hands to browsers: the phone capture page (`/capture`) and the
centre's CA certificate (`/centre-ca.crt`)."""

from fastapi import APIRouter

from server.web import capture, centre_ca

router = APIRouter()
router.include_router(capture.router)
router.include_router(centre_ca.router)

__all__ = ["router"]
