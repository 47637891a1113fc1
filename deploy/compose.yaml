# Router, world, leader and follower as four containers on one network (docs/deploy.md):
#   docker compose -f deploy/compose.yaml up --build --abort-on-container-exit
# Recordings and metrics land in ./runs/$RUN/ (merge: rerun rrd merge runs/$RUN/*.rrd -o run.rrd).
# Options: RUN (run id), WORLD (plant = kinematic LIPM, simhost = MuJoCo), SCENARIO;
# `--profile viewer` adds a web viewer on http://localhost:9090 (set RERUN=connect=rerun+http://viewer:9876/proxy).
# TLS and access control: add -f deploy/compose.tls.yaml.
x-tandem: &tandem
  image: tandem
  build: { context: .., dockerfile: deploy/Dockerfile }
  volumes: ["../runs:/runs"]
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
    command: ["${WORLD:-plant}", "${SCENARIO:-scenarios/paper.toml}", "--run", "${RUN:-compose}",
              "--mode", "client", "--connect", "tcp/router:7447",
              "--rerun", "${RERUN:-save}", "--rerun-dir", "/runs/${RUN:-compose}",
              "--metrics-out", "/runs/${RUN:-compose}/world.json"]

  follower:
    <<: *tandem
    depends_on: [simhost]
    command: ["follower", "${SCENARIO:-scenarios/paper.toml}", "--run", "${RUN:-compose}",
              "--mode", "client", "--connect", "tcp/router:7447",
              "--rerun", "${RERUN:-save}", "--rerun-dir", "/runs/${RUN:-compose}"]

  leader:
    <<: *tandem
    depends_on: [follower]
    command: ["leader", "${SCENARIO:-scenarios/paper.toml}", "--run", "${RUN:-compose}",
              "--mode", "client", "--connect", "tcp/router:7447",
              "--rerun", "${RERUN:-save}", "--rerun-dir", "/runs/${RUN:-compose}"]

  viewer:
    <<: *tandem
    profiles: [viewer]
    entrypoint: ["rerun"]
    command: ["--serve-web", "--bind", "0.0.0.0", "--port", "9876", "--web-viewer-port", "9090"]
    ports: ["9090:9090", "9876:9876"]
