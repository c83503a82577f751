# rksp image: the CLI now, the REST service once it lands (issue: service).
# Build from the repository root:  docker build -f docker/Dockerfile -t rksp .
FROM python:3.11-slim
# a C compiler: the closed-loop step is compiled once and cached (else the slower CasADi VM)
RUN apt-get update && apt-get install -y --no-install-recommends gcc libc6-dev \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /opt/rksp
COPY pyproject.toml README.md ./
COPY dynamics ./dynamics
COPY planner ./planner
COPY mission ./mission
COPY service ./service
COPY clients ./clients
RUN pip install --no-cache-dir ./clients . && rm -rf /opt/rksp/*
WORKDIR /work
ENV MPLBACKEND=Agg
ENTRYPOINT ["rksp"]
CMD ["demo", "--plot", "/tmp/rksp-demo.png"]
