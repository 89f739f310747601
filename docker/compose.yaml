# Sapling's services on several containers (or hosts) around one Zenoh router.
#   docker compose -f docker/compose.yaml up --build
# Each service is started on its own (no supervisor: compose restarts them), joins the router through
# SAPLING_ZENOH_CONNECT, and listens on its container's address so peers can reach it directly.
# To spread the services over hosts, run the router on one host and point SAPLING_ZENOH_CONNECT at it.

x-sapling: &sapling
  image: sapling
  build:
    context: ..
    dockerfile: docker/Dockerfile
  restart: on-failure
  depends_on: [router]
  volumes: ["../recordings/compose:/data/run"]
  environment:
    SAPLING_ROBOT: robot0
    SAPLING_ZENOH_CONNECT: tcp/router:7447
    SAPLING_ZENOH_LISTEN: tcp/0.0.0.0:7448

services:
  router:
    image: eclipse/zenoh:1.10.2
    command: ["--no-multicast-scouting", "--listen", "tcp/0.0.0.0:7447"]
    ports: ["7447:7447"]

  recorder:
    <<: *sapling
    command: ["python", "-m", "services.recorder", "--out", "/data/run"]

  sim:
    <<: *sapling
    # no supervisor announces the start here, so the sim steps at once
    command: ["python", "-m", "services.sim_service", "--world", "default", "--speed", "1", "--no-wait",
              "--run-dir", "/data/run"]

  mapper:
    <<: *sapling
    command: ["python", "-m", "services.mapper_service", "--world", "default", "--run-dir", "/data/run"]

  tour:
    <<: *sapling
    restart: "no"
    command: ["python", "-m", "services.tour", "--world", "default", "--run-dir", "/data/run"]
