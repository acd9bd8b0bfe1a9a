# PostgreSQL + the API + workers. From the repository root:
#   docker compose -f docker/compose.yml up --build --scale worker=4
# More worker hosts join by running the same image's `babt worker` with DATABASE_URL pointing at
# this PostgreSQL: the database is the queue and the record, nothing else is shared.
# What one PostgreSQL carries against the number of workers: benchmarks/bench_scaleout.py (the
# figures are in the README, "Scale-out on one PostgreSQL").
name: babt

x-babt-env: &babt-env
  DATABASE_URL: postgresql+psycopg://babt:babt@db:5432/babt
  BABT_LEASE_SECONDS: "30"
  BABT_HEARTBEAT_SECONDS: "5"
  BABT_MAX_ATTEMPTS: "3"
  BABT_STOP_GRACE_SECONDS: "20"
  NUMBA_CACHE_DIR: /var/cache/babt/numba

x-babt-image: &babt-image
  image: babt:latest
  build:
    context: ..
    dockerfile: docker/Dockerfile

services:
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: babt
      POSTGRES_PASSWORD: babt
      POSTGRES_DB: babt
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U babt -d babt"]
      interval: 5s
      timeout: 3s
      retries: 20

  api:
    <<: *babt-image
    command: ["babt", "serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "0"]
    environment:
      <<: *babt-env
    ports:
      - "8000:8000"
    depends_on:
      db:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=4).status != 200)"]
      interval: 10s
      timeout: 5s
      start_period: 30s
      retries: 3

  worker:
    <<: *babt-image
    command: ["babt", "worker", "--concurrency", "1"]
    environment:
      <<: *babt-env
      BABT_WORKER_ALIVE_FILE: /tmp/babt-worker-alive
    depends_on:
      db:
        condition: service_healthy
    stop_grace_period: 40s
    healthcheck:
      test: ["CMD", "python", "-c", "import os, sys, time; sys.exit(time.time() - os.path.getmtime('/tmp/babt-worker-alive') > 30)"]
      interval: 15s
      timeout: 5s
      start_period: 60s
      retries: 3

volumes:
  pgdata: {}
