# Mutual TLS and the router's access control on top of compose.yaml (`tandem topology
# --compose --tls` writes it from deploy/topology.py; a test checks it):
#   deploy/tls/make-test-certs.sh certs router  # once: a test CA, a certificate per role
#   docker compose -f deploy/compose.yaml -f deploy/compose.tls.yaml up --build --abort-on-container-exit
# Each container sees only the certificate directory; the role picks its own certificate.
x-certs: &certs
  volumes: ["../runs:/runs", "../certs:/etc/tandem/certs:ro"]

services:
  router:
    <<: *certs
    command: ["router", "--tls", "/etc/tandem/certs", "--listen", "tls/0.0.0.0:7447"]
  simhost:
    <<: *certs
    command: ["simhost", "${SCENARIO:-scenarios/paper.toml}", "--world", "${WORLD:-mujoco}", "--run", "${RUN:-compose}", "--rerun", "${RERUN:-save}", "--rerun-dir", "/runs/${RUN:-compose}", "--mode", "client", "--connect", "tls/router:7447", "--tls", "/etc/tandem/certs", "--metrics-out", "/runs/${RUN:-compose}/world.json"]
  follower:
    <<: *certs
    command: ["follower", "${SCENARIO:-scenarios/paper.toml}", "--run", "${RUN:-compose}", "--rerun", "${RERUN:-save}", "--rerun-dir", "/runs/${RUN:-compose}", "--connect", "tls/router:7447", "--tls", "/etc/tandem/certs", "--kind", "improved", "--stabiliser", "${STABILISER:-on}", "--follower", "predictive"]
  leader:
    <<: *certs
    command: ["leader", "${SCENARIO:-scenarios/paper.toml}", "--run", "${RUN:-compose}", "--rerun", "${RERUN:-save}", "--rerun-dir", "/runs/${RUN:-compose}", "--connect", "tls/router:7447", "--tls", "/etc/tandem/certs", "--kind", "improved", "--stabiliser", "${STABILISER:-on}"]
