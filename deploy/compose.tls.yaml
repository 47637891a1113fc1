# Mutual TLS and the router's access control on top of compose.yaml:
#   deploy/tls/make-test-certs.sh certs router      # once: a test CA and one certificate per role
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
    command: ["${WORLD:-plant}", "${SCENARIO:-scenarios/paper.toml}", "--run", "${RUN:-compose}",
              "--tls", "/etc/tandem/certs", "--connect", "tls/router:7447",
              "--rerun", "${RERUN:-save}", "--rerun-dir", "/runs/${RUN:-compose}",
              "--metrics-out", "/runs/${RUN:-compose}/world.json"]
  follower:
    <<: *certs
    command: ["follower", "${SCENARIO:-scenarios/paper.toml}", "--run", "${RUN:-compose}",
              "--tls", "/etc/tandem/certs", "--connect", "tls/router:7447",
              "--rerun", "${RERUN:-save}", "--rerun-dir", "/runs/${RUN:-compose}"]
  leader:
    <<: *certs
    command: ["leader", "${SCENARIO:-scenarios/paper.toml}", "--run", "${RUN:-compose}",
              "--tls", "/etc/tandem/certs", "--connect", "tls/router:7447",
              "--rerun", "${RERUN:-save}", "--rerun-dir", "/runs/${RUN:-compose}"]
