"""Persistence: SQLAlchemy models, engine and migrations, the queries the server needs."""
