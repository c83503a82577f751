# The scale-out topology: one Redis, two API replicas, two planning workers.
# `rksp worker` is the RQ worker command of the scale-out issue: it takes the
# planning and re-planning jobs the API replicas put on Redis and writes the results
# back there; every API and worker reaches the one Redis at RKSP_REDIS_URL.
#
# Build context is the repository root (docker/Dockerfile); from the root:
#     docker compose -f docker/compose.yaml up --build
# API replicas on http://localhost:8001 and http://localhost:8002.

name: rksp

services:
  redis:
    image: redis:7
    # append-only file: sessions and queued jobs survive a Redis restart
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  api-a:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: rksp:latest
    environment:
      RKSP_REDIS_URL: "redis://redis:6379/0"
    ports:
      - "8001:8000"
    depends_on:
      redis:
        condition: service_healthy
    # ready: the store (Redis) answers and the planning workers are warm
    healthcheck:
      test: ["CMD", "python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=4).status != 200)"]
      interval: 10s
      timeout: 5s
      start_period: 30s
      retries: 3
    restart: unless-stopped

  api-b:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: rksp:latest
    environment:
      RKSP_REDIS_URL: "redis://redis:6379/0"
    ports:
      - "8002:8000"
    depends_on:
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=4).status != 200)"]
      interval: 10s
      timeout: 5s
      start_period: 30s
      retries: 3
    restart: unless-stopped

  worker-a:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: rksp:latest
    command: ["rksp", "worker"]
    environment:
      RKSP_REDIS_URL: "redis://redis:6379/0"
    depends_on:
      redis:
        condition: service_healthy
    # the image's HEALTHCHECK probes the API port, where a worker does not listen
    healthcheck:
      disable: true
    restart: unless-stopped

  worker-b:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: rksp:latest
    command: ["rksp", "worker"]
    environment:
      RKSP_REDIS_URL: "redis://redis:6379/0"
    depends_on:
      redis:
        condition: service_healthy
    healthcheck:
      disable: true
    restart: unless-stopped

volumes:
  redis-data:
