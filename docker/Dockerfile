# The gcs-planner service. Build from the repository root:
#   docker build -f docker/Dockerfile -t gcs-planner .
# Run (API on the host's loopback only; data in a volume):
#   docker run -p 127.0.0.1:8000:8000 -v gcs-data:/data -e GCS_PLANNER_API_TOKEN=... gcs-planner

FROM python:3.11-slim AS build
WORKDIR /src
COPY pyproject.toml README.md ./
COPY gcs_planner ./gcs_planner
COPY mission ./mission
RUN pip wheel --no-cache-dir --wheel-dir /wheels .

FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    MPLBACKEND=Agg \
    MPLCONFIGDIR=/tmp/matplotlib \
    GCS_PLANNER_DATA_DIR=/data
COPY --from=build /wheels /wheels
RUN pip install --no-cache-dir /wheels/*.whl \
    && rm -rf /wheels \
    && useradd --create-home --uid 10001 --shell /usr/sbin/nologin gcs \
    && mkdir -p /data \
    && chown gcs:gcs /data
USER gcs
WORKDIR /home/gcs
VOLUME ["/data"]
EXPOSE 8000
# Ready = the database answers and the plan workers are up (GET /readyz is 200).
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=4).status == 200 else 1)"]
# Inside the container the service must listen on all interfaces; publish the port on the
# host's 127.0.0.1 (as compose.yaml does) unless the API token is set and the network trusted.
CMD ["gcs-planner", "serve", "--host", "0.0.0.0", "--port", "8000"]
