# The rksp image: the REST service (`rksp serve`) by default, the same image runs
# `rksp worker` (the RQ worker of the scale-out issue) and the CLI.
#
# The build context is the repository root:
#     docker build -f docker/Dockerfile -t rksp .
# (docker/Dockerfile.dockerignore keeps .git, .venv and caches out of the context.)
#
# Two stages: `build` installs the two local distributions (rksp-client, then rksp;
# the built-in scenarios and the vehicle table are package data of the wheel) into a
# virtual environment; `runtime` gets that environment, a C compiler and a warm
# cache of the compiled model, and no sources.

FROM python:3.11-slim AS build
ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1
RUN python -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH
WORKDIR /src
# what the two wheels are built from (pyproject.toml's package-dir and readme)
COPY pyproject.toml README.md ./
COPY dynamics ./dynamics
COPY planner ./planner
COPY mission ./mission
COPY service ./service
COPY clients ./clients
# non-editable: wheels of rksp-client and rksp with their runtime dependencies
RUN pip install ./clients .


FROM python:3.11-slim AS runtime
# gcc: the planner compiles its CasADi functions (closed-loop step, rollouts, tracker)
# to C at run time and caches them under $RKSP_CACHE_DIR; without a compiler it falls
# back to CasADi's VM, several times slower.
RUN apt-get update \
    && apt-get install -y --no-install-recommends gcc libc6-dev \
    && rm -rf /var/lib/apt/lists/*
RUN groupadd --system --gid 10001 rksp \
    && useradd --system --uid 10001 --gid rksp --create-home --home-dir /home/rksp rksp \
    && mkdir -p /data /var/cache/rksp \
    && chown rksp:rksp /data /var/cache/rksp
COPY --from=build /opt/venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH \
    RKSP_CACHE_DIR=/var/cache/rksp \
    RKSP_DATA_DIR=/data \
    MPLBACKEND=Agg \
    PYTHONUNBUFFERED=1
USER rksp
WORKDIR /home/rksp
# Warm the compiled cache as the run-time user, so the first request does not compile:
# a short plan of a built-in scenario (RKP steer rollouts, NPO follower, flyability
# replay, certificate stepper), then the service worker's own warm-up (closed-loop
# step, its rollout, the LRK tracker).  Other speeds compile once, on first use, into
# the same (writable) cache.
RUN rksp plan open-water --time-budget 10 -o /tmp/warm-plan.json \
    && python -c "from rksp.service.jobs import warm_up; print(f'warm-up {warm_up():.2f} s')" \
    && rm -f /tmp/warm-plan.json \
    && ls "$RKSP_CACHE_DIR"
# the embedded store's SQLite file (when RKSP_REDIS_URL is not set)
VOLUME ["/data"]
EXPOSE 8000
# no curl in slim images: python's urllib; /livez answers as soon as the app serves
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/livez', timeout=4).status != 200)"]
CMD ["rksp", "serve", "--host", "0.0.0.0", "--port", "8000"]
