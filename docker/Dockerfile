# rksp image: the CLI now, the REST service once it lands (issue: service).
# Build from the repository root:  docker build -f docker/Dockerfile -t rksp .
FROM python:3.11-slim
WORKDIR /opt/rksp
COPY pyproject.toml README.md ./
COPY dynamics ./dynamics
COPY planner ./planner
COPY service ./service
COPY clients ./clients
RUN pip install --no-cache-dir .
ENV MPLBACKEND=Agg
ENTRYPOINT ["rksp"]
CMD ["demo", "--plot", "/tmp/rksp-demo.png"]
