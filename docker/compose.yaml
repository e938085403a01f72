# Two topologies of the same image. From the repository root:
#
# One machine (the default): the service with its local worker pool and SQLite, beside a mock
# autopilot vehicle configured as "sim":
#   docker compose -f docker/compose.yaml up --build
# then http://127.0.0.1:8000/docs
#
# Scale-out (docs/service.md, "Scale-out"): two API replicas, two Celery plan workers, the one
# owner of the vehicle links, PostgreSQL, Redis and a mock vehicle:
#   docker compose -f docker/compose.yaml --profile scale-out up --build api worker vehicles
# then http://127.0.0.1:8001/docs and http://127.0.0.1:8002/docs (either replica serves all).
name: gcs-planner

x-scale-out-environment: &scale-out-environment
  GCS_PLANNER_DATABASE_URL: postgresql+psycopg://gcs:gcs@postgres:5432/gcs
  GCS_PLANNER_BROKER_URL: redis://redis:6379/0
  GCS_PLANNER_API_TOKEN: ${GCS_PLANNER_API_TOKEN:-}

services:
  planner:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: gcs-planner:latest
    command:
      - gcs-planner
      - serve
      - --host
      - 0.0.0.0
      - --port
      - "8000"
      - --vehicle
      - sim=udpout:vehicle:14550,ardupilot
    environment:
      GCS_PLANNER_WORKERS: "2"
      GCS_PLANNER_API_TOKEN: ${GCS_PLANNER_API_TOKEN:-}
    ports:
      - "127.0.0.1:8000:8000"
    volumes:
      - planner-data:/data
    depends_on:
      - vehicle
    restart: unless-stopped

  vehicle:
    image: gcs-planner:latest
    pull_policy: never
    command:
      - gcs-planner
      - mock-autopilot
      - --listen
      - udpin:0.0.0.0:14550
      - --profile
      - ardupilot
      - --state
      - /data/vehicle-mission.waypoints
    volumes:
      - vehicle-data:/data
    restart: unless-stopped

  # --- scale-out ------------------------------------------------------------------------------

  postgres:
    profiles: [scale-out]
    image: postgres:16
    environment:
      POSTGRES_USER: gcs
      POSTGRES_PASSWORD: gcs
      POSTGRES_DB: gcs
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "gcs", "-d", "gcs"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  redis:
    profiles: [scale-out]
    image: redis:7
    # The broker and the event streams: nothing is kept on disk (the sweep re-enqueues what a
    # restarted Redis lost from the database).
    command: ["redis-server", "--save", "", "--appendonly", "no"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  api:
    profiles: [scale-out]
    image: gcs-planner:latest
    pull_policy: never
    deploy:
      replicas: 2
    command:
      - gcs-planner
      - serve
      - --host
      - 0.0.0.0
      - --port
      - "8000"
      - --vehicle
      - fleet=udpout:fleet-vehicle:14550,ardupilot
    environment: *scale-out-environment
    ports:
      - "127.0.0.1:8001-8002:8000"
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_healthy
    restart: unless-stopped

  worker:
    profiles: [scale-out]
    image: gcs-planner:latest
    pull_policy: never
    deploy:
      replicas: 2
    command: ["gcs-planner", "worker", "--concurrency", "2"]
    environment: *scale-out-environment
    healthcheck:
      disable: true  # the image's check asks the API port, which a worker has not
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_healthy
    restart: unless-stopped

  vehicles:
    profiles: [scale-out]
    image: gcs-planner:latest
    pull_policy: never
    command:
      - gcs-planner
      - vehicles
      - --vehicle
      - fleet=udpout:fleet-vehicle:14550,ardupilot
    environment: *scale-out-environment
    healthcheck:
      disable: true
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_healthy
      fleet-vehicle:
        condition: service_started
    restart: unless-stopped

  fleet-vehicle:
    profiles: [scale-out]
    image: gcs-planner:latest
    pull_policy: never
    command:
      - gcs-planner
      - mock-autopilot
      - --listen
      - udpin:0.0.0.0:14550
      - --profile
      - ardupilot
    restart: unless-stopped

volumes:
  planner-data:
  vehicle-data:
  postgres-data:
