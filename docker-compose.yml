# Taiso community server + PostgreSQL. `docker compose up -d`; the server waits for the database
# to be healthy, migrates it on start and listens on port 8000. Set TAISO_DB_PASSWORD in .env.
name: taiso
services:
  db:
    image: postgres:15
    environment:
      POSTGRES_USER: taiso
      POSTGRES_PASSWORD: ${TAISO_DB_PASSWORD:-change-me}
      POSTGRES_DB: taiso
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U taiso -d taiso"]
      interval: 5s
      timeout: 3s
      retries: 30
    restart: unless-stopped

  server:
    build: .
    environment:
      DATABASE_URL: postgresql://taiso:${TAISO_DB_PASSWORD:-change-me}@db:5432/taiso
      TAISO_GRACE_S: "30"
    command: [".venv/bin/taiso", "serve", "--host", "0.0.0.0", "--port", "8000",
              "--wait-for-db", "60"]
    depends_on:
      db:
        condition: service_healthy
    ports:
      - "8000:8000"
    healthcheck:
      test: ["CMD", ".venv/bin/python", "-c",
             "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz')"]
      interval: 10s
      timeout: 5s
      retries: 5
    restart: unless-stopped

volumes:
  pgdata:
