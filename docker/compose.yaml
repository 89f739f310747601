# Sapling across containers: a Zenoh router, the robot (the supervisor with the sim, the controller, the
# mapper and the recorder) and a workstation (an agent running the planners, the detectors and the
# explorer). Every link is TLS with mutual authentication and the run's access control; the robot's
# processes are peers of each other and each is linked to the router, the workstation's are the router's
# clients (a Zenoh router relays between those, not between peers). The same commands run on network namespaces
# in tests/services/test_hosts.py (test_the_compose_file_s_commands_...), which reads them from this file.
#
#   sapling keys init run-keys --hosts robot,ws          # once, in the repository folder (keep ca.key private)
#   docker compose -f docker/compose.yaml up --build --abort-on-container-exit
#
# The recording goes to recordings/compose/run/. To put the workstation on another machine, run its
# service there (same image, same keys without ca.key) and publish the router's port on an interface that
# machine reaches; as written, the router's port is published on this machine's loopback only (for
# `sapling status --endpoint tls/127.0.0.1:7448 --keys run-keys`).

x-sapling: &sapling
  image: sapling
  build:
    context: ..
    dockerfile: docker/Dockerfile
  volumes:
    - ../run-keys:/keys:ro
    - ../recordings/compose:/data

services:
  router:
    <<: *sapling
    command: ["sapling", "router", "--listen", "tls/0.0.0.0:7448", "--keys", "/keys"]
    ports: ["127.0.0.1:7448:7448"]

  ws:
    <<: *sapling
    depends_on: [router]
    command: ["sapling", "agent", "--name", "ws", "--router", "tls/router:7448", "--keys", "/keys",
              "--work", "/data/ws"]

  robot:
    <<: *sapling
    depends_on: [router, ws]
    command: ["sapling", "explore", "--router", "tls/router:7448", "--keys", "/keys",
              "--place", "explorer=ws,global_planner=ws,frontier_global=ws,frontier_local=ws",
              "--speed", "max", "--record", "/data/run", "--json", "/data/explore.json"]
