# One image for every Sapling role: the supervisor and its services, an agent, the router, the tools.
#   docker build -f docker/Dockerfile -t sapling .
#   docker run --rm sapling sapling bench --scene seed_2d --planner rrt_connect
# docker/compose.yaml runs a whole run across containers with TLS and access control.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 MUJOCO_GL=egl PIP_NO_CACHE_DIR=1
# EGL/GL libraries MuJoCo loads when it renders (the services do not render, the viewer tools may)
RUN apt-get update && apt-get install -y --no-install-recommends libegl1 libgl1 libglib2.0-0 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/sapling
COPY pyproject.toml README.md ./
COPY rrtcore ./rrtcore
COPY sim ./sim
COPY services ./services
RUN python -m pip install .
# the first run compiles rrtcore's numba kernels (cache=True): do it here, so containers start without that wait
RUN python -m rrtcore.kernels.warm

WORKDIR /data
CMD ["sapling", "--help"]
