"""Sockets of the community server: capture and display endpoints, the session hub, rooms."""
