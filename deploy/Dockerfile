# One image for every role; the role is the command:
#   docker build -f deploy/Dockerfile -t tandem .
#   docker run --rm tandem router
#   docker run --rm -v "$PWD/runs:/runs" tandem leader scenarios/paper.toml --run R \
#       --mode client --connect tcp/ROUTER:7447 --rerun-dir /runs/R
# docs/deploy.md walks through it; deploy/compose.yaml runs all four.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
WORKDIR /opt/tandem

# dependencies first (cached while only the code changes)
COPY pyproject.toml README.md ./
RUN mkdir -p common leader follower simhost deploy \
    && pip install --no-compile . && pip uninstall -y tandem
COPY common common
COPY leader leader
COPY follower follower
COPY simhost simhost
COPY deploy deploy
COPY scenarios scenarios
RUN pip install --no-compile --no-deps .

# not root; runs/ is where recordings and metrics go (mount it)
RUN useradd --create-home --uid 1000 tandem && mkdir /runs && chown tandem /runs
USER tandem
VOLUME ["/runs"]
EXPOSE 7447
STOPSIGNAL SIGINT
ENTRYPOINT ["tandem"]
CMD ["--help"]
