# Router, world, follower and leader as four containers on one network (docs/deploy.md):
# `tandem topology --compose` writes it from deploy/topology.py (a test checks it).
#   export TANDEM_RUN_KEY=$(openssl rand -hex 32)  # the run key every process shares
#   docker compose -f deploy/compose.yaml up --build --abort-on-container-exit
# Recordings and metrics land in ./runs/$RUN/. Options: RUN, SCENARIO, WORLD (mujoco or
# lipm: then STABILISER=off), RERUN; `--profile viewer` adds a web viewer on
# http://localhost:9090 (set RERUN=connect=rerun+http://viewer:9876/proxy).
# TLS and access control: add -f deploy/compose.tls.yaml.
x-tandem: &tandem
  image: tandem
  build: { context: .., dockerfile: deploy/Dockerfile }
  volumes: ["../runs:/runs"]
  environment: { TANDEM_RUN_KEY: "${TANDEM_RUN_KEY:?the run key, 64 hex digits}" }
  stop_signal: SIGINT
  stop_grace_period: 10s

services:
  router:
    <<: *tandem
    command: ["router", "--listen", "tcp/0.0.0.0:7447"]
    ports: ["7447:7447"]

  simhost:
    <<: *tandem
    depends_on: [router]
    command: ["simhost", "${SCENARIO:-scenarios/paper.toml}", "--world", "${WORLD:-mujoco}", "--run", "${RUN:-compose}", "--rerun", "${RERUN:-save}", "--rerun-dir", "/runs/${RUN:-compose}", "--mode", "client", "--connect", "tcp/router:7447", "--metrics-out", "/runs/${RUN:-compose}/world.json"]

  follower:
    <<: *tandem
    depends_on: [simhost]
    command: ["follower", "${SCENARIO:-scenarios/paper.toml}", "--run", "${RUN:-compose}", "--rerun", "${RERUN:-save}", "--rerun-dir", "/runs/${RUN:-compose}", "--connect", "tcp/router:7447", "--kind", "improved", "--stabiliser", "${STABILISER:-on}", "--follower", "predictive"]

  leader:
    <<: *tandem
    depends_on: [follower]
    command: ["leader", "${SCENARIO:-scenarios/paper.toml}", "--run", "${RUN:-compose}", "--rerun", "${RERUN:-save}", "--rerun-dir", "/runs/${RUN:-compose}", "--connect", "tcp/router:7447", "--kind", "improved", "--stabiliser", "${STABILISER:-on}"]

  viewer:
    <<: *tandem
    profiles: [viewer]
    entrypoint: ["rerun"]
    command: ["--serve-web", "--bind", "0.0.0.0", "--port", "9876", "--web-viewer-port", "9090"]
    ports: ["9090:9090", "9876:9876"]
