# The Taiso community server. The image is built with the project's own set-up script, the same
# step the README's set-up runs (scripts/setup: a venv in /app/.venv with `pip install -e .[dev]`).
FROM python:3.11-slim-bookworm
WORKDIR /app
COPY . .
RUN scripts/setup
ENV DATABASE_URL=sqlite:////data/taiso.db
VOLUME ["/data"]
EXPOSE 8000
# `taiso serve` migrates the database to the newest revision before it accepts connections.
CMD [".venv/bin/taiso", "serve", "--host", "0.0.0.0", "--port", "8000", "--wait-for-db", "60"]
