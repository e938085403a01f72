# The planning service beside a mock autopilot vehicle. From the repository root:
#   docker compose -f docker/compose.yaml up --build
# then http://127.0.0.1:8000/docs ; the vehicle is configured as "sim".
name: gcs-planner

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

volumes:
  planner-data:
  vehicle-data:
