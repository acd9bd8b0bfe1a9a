# babt: API and worker image. Build from the repository root:
#   docker build -f docker/Dockerfile -t babt .
# The same image runs `babt serve` (API) and `babt worker` (see compose.yml).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/var/cache/babt/numba \
    NUMBA_NUM_THREADS=1 \
    DATABASE_URL=sqlite:////var/lib/babt/babt.db

RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin babt \
    && mkdir -p /var/cache/babt/numba /var/lib/babt \
    && chown -R babt:babt /var/cache/babt /var/lib/babt

WORKDIR /opt/babt
COPY pyproject.toml README.md ./
COPY solver ./solver
COPY service ./service
COPY migrations ./migrations
COPY examples ./examples
RUN pip install . && rm -rf build

USER babt
# Compile the numba kernels into NUMBA_CACHE_DIR now, so a worker starts warm.
RUN python -c "import solver; solver.warm_up()"

EXPOSE 8000
HEALTHCHECK --interval=15s --timeout=5s --start-period=20s --retries=3 \
  CMD ["python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status != 200)"]
CMD ["babt", "serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "0"]
