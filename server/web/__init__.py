"""Web pages the server hands to browsers: the phone capture page (`/capture`)."""

from server.web.capture import router

__all__ = ["router"]
