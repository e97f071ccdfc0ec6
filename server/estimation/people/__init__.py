"""People tracking for a depth camera watching the play area (thesis §5.3, SPEC §9 last item)."""
