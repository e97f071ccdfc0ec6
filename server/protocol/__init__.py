"""Message and file schemas shared by every edge of the system (pydantic v2)."""
